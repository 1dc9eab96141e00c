// The GENEA 2023 dataset layout: ROOT/{trn,val,tst}/{main-agent,interloctr}/{bvh,wav,tsv}/
// <prefix>_<main-agent|interloctr>.<ext>, plus ROOT/<split>/metadata.csv (header row, then
// prefix, main-agent id, main-agent fingers flag, interlocutor id, interlocutor fingers flag; the
// flag may be spelt fingers_incl/finger_incl/fingers_excl/finger_excl). A UTF-8 byte-order mark before
// the header is accepted; a first line that is not exactly the header
// "prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers" (any case) throws
// gxl::Error "metadata.csv:LINE: header is ...".
// An archive that unpacked to ROOT/<split>/<split>/ (tst.zip -> tst/tst/) is read from the inner folder,
// one level deep, and `notes` says so.
// Contract: scan_genea lists every session of the splits present. Each stream keeps its OWN speaker
// id (the reference code gave the interlocutor the main agent's). A session whose required file is
// missing or empty (wav and tsv of both streams, main-agent bvh outside tst) or that has no metadata
// row is reported in `skipped` by name with the reason, never fatal. A malformed metadata row
// (missing field, non-numeric or over-long id, unknown flag, a prefix that is not a plain file name or not
// UTF-8, a prefix listed twice) throws gxl::Error "metadata.csv:LINE: ...".
// Speaker map: the sorted distinct ids of all rows -> dense index 0..n-1.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace gxl {

struct GeneaStream {
  int speaker_id = 0;  // dataset id (1-based in GENEA)
  bool fingers = false;
  std::string bvh, wav, tsv;  // paths; bvh empty when absent (tst main agent, most interlocutors)
};

struct GeneaSession {
  std::string split, name;  // name = metadata prefix, e.g. trn_2023_v0_007
  GeneaStream main, inter;
};

struct GeneaDataset {
  std::string root;
  std::vector<GeneaSession> sessions;  // split order trn, val, tst; then by name
  std::vector<std::string> skipped;    // "<split>/<name>: <reason>"
  std::vector<std::string> notes;      // e.g. "tst: read from tst/tst/ (doubled split folder)"
  std::vector<int> speaker_ids;        // sorted; position = dense index
  int speaker_index(int id) const;     // throws gxl::Error for an id not in the map
};

struct MetadataRow {
  std::string prefix;
  int main_id = 0, inter_id = 0;
  bool main_fingers = false, inter_fingers = false;
  int line = 0;
};
std::vector<MetadataRow> read_metadata(const std::string& path);

GeneaDataset scan_genea(const std::string& root);

}  // namespace gxl

// Feature cache: every stream of a GENEA-layout dataset extracted once into .npy files plus a
// manifest, so training never touches WAV/TSV/BVH or the (possibly 7 GB) word-vector model.
//
// Layout of CACHE/:
//   manifest.json                 written atomically after every finished file
//   <split>/<session>_main_audio.npy   [T, Da] float32 (data/audio_features.h)
//   <split>/<session>_main_text.npy    [T, Dt] float32 (word vectors at frame centres)
//   <split>/<session>_inter_audio.npy, _inter_text.npy   same for the interlocutor
//   <split>/<session>_main_target.npy  [T, P] float32 (data/motion_target.h); absent for tst
// manifest.json: {"format": 1, "config": {fps, sample_rate, audio_features, audio_dim, text_dim,
//   pose_dim, vectors: {path, size, mtime}, and in "moving" target mode only: target: "moving",
//   moving_channels: [[joint, axis], ...] (data/motion_target.h)}, "speakers": ["01", ...] (dense index = position),
//   "skeletons": {"01": skeleton json, ...} (first frame of the speaker's first main-agent BVH),
//   "sessions": [{split, name, frames, main_speaker, inter_speaker (dense), main_audio, ... (file
//   names relative to CACHE), sources: {relpath: fnv1a64 hex}}], "outputs": {file: key}}.
// Frame count rule: T = main-agent BVH frames when present (trn/val), else the whole 30 fps frames
// of the main-agent audio (tst). Audio/text of both streams are computed for exactly T frames:
// audio past its end reads as silence, audio beyond T is ignored.
// Target mode "moving": the moving channels are the union over the trn main-agent BVHs (each session's
// list is kept in its manifest entry as "moving", so a rerun does not parse unchanged BVHs again).
// An output is recomputed only when its key (config + checksums of its sources) changed or the file
// is missing; a rerun with nothing changed writes nothing.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace gxl {

struct CachedSession {
  std::string split, name;
  int64_t frames = 0;
  std::string main_audio, main_text, inter_audio, inter_text, main_target;  // absolute .npy paths; target empty for tst
  int main_speaker = 0, inter_speaker = 0;                                  // dense indices into FeatureCache::speakers
  bool main_fingers = true;  // metadata.csv: the main agent's fingers were captured
};

struct FeatureCache {
  std::string dir;
  int audio_dim = 0, text_dim = 0, pose_dim = 0;
  std::vector<std::string> speakers;  // dataset ids, dense index = position
  std::vector<CachedSession> sessions;
  nlohmann::json skeletons;                                  // per speaker id
  std::string target = "paper";                              // "paper" | "moving"
  nlohmann::json moving_channels = nlohmann::json::array();  // [[joint, axis], ...]; empty in paper mode
};

// Reads CACHE/manifest.json; errors name the field. Does not open the .npy files.
FeatureCache load_cache(const std::string& dir);

struct PrepareOptions {
  std::string data, out, vectors;  // vectors: word-vector model (required for text features)
  int fps = 30;
  std::string target = "paper";  // "paper" | "moving" (data/motion_target.h)
  bool progress_tty = false;     // redraw one progress line instead of printing plain lines
};

struct PrepareReport {
  int computed = 0, kept = 0;        // output files written / already up to date
  std::vector<std::string> skipped;  // sessions skipped with reasons
  std::vector<std::string> warnings;
};

// Runs the extraction; `log` receives progress and messages (one line each, no newline).
PrepareReport prepare_cache(const PrepareOptions& opt, const std::function<void(const std::string&)>& log);

// 64-bit FNV-1a of a file's bytes, as a 16-digit hex string.
std::string file_checksum(const std::string& path);

}  // namespace gxl

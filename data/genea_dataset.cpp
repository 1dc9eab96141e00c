#include "data/genea_dataset.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/utf8.h"

namespace fs = std::filesystem;

namespace gxl {
namespace {

std::string trim(std::string s) {
  s.erase(0, s.find_first_not_of(" \t\r"));
  s.erase(s.find_last_not_of(" \t\r") + 1);
  return s;
}

int parse_id(const std::string& v, const std::string& path, int line, const char* field) {
  GXL_CHECK(
      !v.empty() && std::all_of(v.begin(), v.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }),
      path, ":", line, ": field '", field, "': unknown speaker id '", v, "' (expected a number such as 07)");
  GXL_CHECK(v.size() <= 6, path, ":", line, ": field '", field, "': speaker id '", v,
            "' is too large (at most 6 digits)");
  return std::stoi(v);
}

// A prefix names files inside the split's folders: anything that could leave them (a separator, "..")
// or break the manifest (control characters, invalid UTF-8) is refused.
void check_prefix(const std::string& v, const std::string& path, int line) {
  bool ok = v != "." && v != ".." && valid_utf8(v);
  for (char c : v) ok = ok && c != '/' && c != '\\' && uint8_t(c) >= 0x20 && c != 0x7f;
  GXL_CHECK(ok, path, ":", line, ": field 'prefix': '", v,
            "' is not a plain file name (no '/', '\\', '..', control characters; valid UTF-8)");
}

bool parse_flag(const std::string& v, const std::string& path, int line, const char* field) {
  std::string l = v;
  for (auto& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (l == "fingers_incl" || l == "finger_incl" || l == "incl") return true;
  if (l == "fingers_excl" || l == "finger_excl" || l == "excl") return false;
  fail(path, ":", line, ": field '", field, "': '", v, "' is not fingers_incl/fingers_excl");
}

}  // namespace

std::vector<MetadataRow> read_metadata(const std::string& path) {
  std::ifstream in(path);
  GXL_CHECK(in, "metadata: cannot open '", path, "'");
  std::vector<MetadataRow> rows;
  std::string line;
  std::map<std::string, int> seen;  // prefix -> first line
  int n = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 byte-order mark
    if (trim(line).empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(trim(cell));
    if (!line.empty() && line.back() == ',') f.push_back("");
    static const char* names[5] = {"prefix", "main-agent_id", "main-agent_has_fingers", "interloctr_id",
                                   "interloctr_has_fingers"};
    if (!header_seen) {  // the first non-empty line is the header, exactly (any case)
      header_seen = true;
      bool ok = f.size() == 5;
      for (size_t i = 0; ok && i < 5; ++i) {
        std::string l = f[i];
        for (auto& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
        ok = l == names[i];
      }
      GXL_CHECK(ok, path, ":", n, ": header is '", trim(line),
                "', expected 'prefix,main-agent_id,main-agent_has_fingers,interloctr_id,interloctr_has_fingers'");
      continue;
    }
    for (size_t i = f.size(); i < 5; ++i)
      fail(path, ":", n, ": missing field '", names[i], "' (", f.size(), " of 5 fields)");
    for (size_t i = 0; i < 5; ++i) GXL_CHECK(!f[i].empty(), path, ":", n, ": field '", names[i], "' is empty");
    GXL_CHECK(f.size() == 5, path, ":", n, ": ", f.size(), " fields, expected 5");
    MetadataRow r;
    r.prefix = f[0];
    check_prefix(r.prefix, path, n);
    const auto [at, fresh] = seen.emplace(r.prefix, n);
    GXL_CHECK(fresh, path, ":", n, ": prefix '", r.prefix, "' repeats line ", at->second,
              " (each session is listed once)");
    r.main_id = parse_id(f[1], path, n, names[1]);
    r.main_fingers = parse_flag(f[2], path, n, names[2]);
    r.inter_id = parse_id(f[3], path, n, names[3]);
    r.inter_fingers = parse_flag(f[4], path, n, names[4]);
    r.line = n;
    rows.push_back(r);
  }
  return rows;
}

int GeneaDataset::speaker_index(int id) const {
  auto it = std::lower_bound(speaker_ids.begin(), speaker_ids.end(), id);
  GXL_CHECK(it != speaker_ids.end() && *it == id, "unknown speaker id ", id, " (dataset ", root, " has ",
            speaker_ids.size(), " speakers)");
  return int(it - speaker_ids.begin());
}

GeneaDataset scan_genea(const std::string& root) {
  GXL_CHECK(fs::is_directory(root), "dataset: '", root, "' is not a directory");
  GeneaDataset ds;
  ds.root = root;
  std::set<int> ids;
  int splits = 0;
  for (const std::string split : {"trn", "val", "tst"}) {
    fs::path dir = fs::path(root) / split;
    if (!fs::is_directory(dir)) continue;
    ++splits;
    // tst.zip may unpack to tst/tst/: one doubled level is accepted.
    if (!fs::exists(dir / "metadata.csv") && fs::is_directory(dir / split) &&
        fs::exists(dir / split / "metadata.csv")) {
      dir /= split;
      ds.notes.push_back(split + ": read from " + split + "/" + split + "/ (doubled split folder, as unpacked)");
    }
    const fs::path meta = dir / "metadata.csv";
    if (!fs::exists(meta)) {
      ds.skipped.push_back(split + ": no metadata.csv, split ignored");
      continue;
    }
    auto rows = read_metadata(meta.string());
    std::set<std::string> listed;
    std::sort(rows.begin(), rows.end(), [](const MetadataRow& a, const MetadataRow& b) { return a.prefix < b.prefix; });
    for (const auto& r : rows) {
      listed.insert(r.prefix);
      ids.insert(r.main_id);
      ids.insert(r.inter_id);
      GeneaSession s;
      s.split = split;
      s.name = r.prefix;
      auto file = [&](const char* role, const char* kind) {
        return (dir / role / kind / (r.prefix + "_" + role + "." + kind)).string();
      };
      s.main = {r.main_id, r.main_fingers, file("main-agent", "bvh"), file("main-agent", "wav"),
                file("main-agent", "tsv")};
      s.inter = {r.inter_id, r.inter_fingers, file("interloctr", "bvh"), file("interloctr", "wav"),
                 file("interloctr", "tsv")};
      std::string why;
      auto need = [&](const std::string& p, bool allow_empty) {
        if (!why.empty()) return;
        if (!fs::exists(p))
          why = "missing " + fs::relative(p, root).string();
        else if (!allow_empty && fs::file_size(p) == 0)
          why = "empty " + fs::relative(p, root).string();
      };
      need(s.main.wav, false);
      need(s.inter.wav, false);
      need(s.main.tsv, true);  // an empty transcript is silence, not an error
      need(s.inter.tsv, true);
      if (split != "tst") need(s.main.bvh, false);
      if (split == "tst") s.main.bvh.clear();  // tst motion is what the model must generate
      if (!fs::exists(s.inter.bvh)) s.inter.bvh.clear();
      if (!why.empty()) {
        ds.skipped.push_back(split + "/" + r.prefix + ": " + why);
        continue;
      }
      ds.sessions.push_back(std::move(s));
    }
    // Files on disk without a metadata row are reported, not guessed.
    const fs::path wavdir = dir / "main-agent" / "wav";
    if (fs::is_directory(wavdir)) {
      std::vector<std::string> orphans;
      for (const auto& e : fs::directory_iterator(wavdir)) {
        std::string stem = e.path().stem().string();
        const std::string suffix = "_main-agent";
        if (stem.size() > suffix.size() && stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) == 0) {
          stem.resize(stem.size() - suffix.size());
          if (!listed.count(stem)) orphans.push_back(stem);
        }
      }
      std::sort(orphans.begin(), orphans.end());
      for (auto& o : orphans) ds.skipped.push_back(split + "/" + o + ": no row in metadata.csv");
    }
  }
  GXL_CHECK(splits > 0, "dataset: '", root, "' has none of trn/, val/, tst/");
  ds.speaker_ids.assign(ids.begin(), ids.end());
  return ds;
}

}  // namespace gxl

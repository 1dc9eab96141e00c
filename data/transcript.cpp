#include "data/transcript.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace gxl {
namespace {

bool parse_time(const std::string& s, double* out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (errno || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string t;
  while (is >> t) out.push_back(t);
  return out;
}

// Appends the cleaned words of `text` sharing [start, end) evenly.
void add_words(std::vector<Word>& out, double start, double end, const std::string& text) {
  std::vector<std::string> toks;
  for (const auto& t : split_ws(text)) {
    std::string c = clean_word(t);
    if (!c.empty()) toks.push_back(c);
  }
  const double step = toks.empty() ? 0 : (end - start) / toks.size();
  for (size_t i = 0; i < toks.size(); ++i)
    out.push_back({start + step * i, i + 1 == toks.size() ? end : start + step * (i + 1), toks[i]});
}

}  // namespace

std::string clean_word(const std::string& token) {
  static const std::string strip = ",.!?;:\"()[]{}";
  std::string s;
  for (char c : token)
    if (strip.find(c) == std::string::npos) s.push_back(c);
  while (!s.empty() && s.front() == '\'') s.erase(s.begin());
  while (!s.empty() && s.back() == '\'') s.pop_back();
  if (!s.empty() && s.find_first_not_of('#') == std::string::npos) return "laughter";  // "#", "###"
  std::string low = s;
  for (auto& c : low) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (low == "sil" || low == "sp" || low == "spn" || low == "<eps>" || low == "<sil>") return "";
  return s;
}

std::vector<Word> read_tsv(const std::string& path, std::vector<std::string>* warnings) {
  std::ifstream in(path);
  GXL_CHECK(in, "transcript: cannot open '", path, "'");
  std::vector<Word> words;
  std::string line;
  int lineno = 0;
  auto skip = [&](size_t fields) {
    const std::string w = path + ":" + std::to_string(lineno) + ": " + std::to_string(fields) +
                          " field(s), expected start<TAB>end<TAB>text; line skipped";
    if (warnings)
      warnings->push_back(w);
    else
      std::fprintf(stderr, "warning: %s\n", w.c_str());
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::string f0, f1, text;
    if (line.find('\t') != std::string::npos) {
      const size_t a = line.find('\t');
      const size_t b = line.find('\t', a + 1);
      f0 = line.substr(0, a);
      f1 = b == std::string::npos ? line.substr(a + 1) : line.substr(a + 1, b - a - 1);
      text = b == std::string::npos ? "" : line.substr(b + 1);
      auto trim = [](std::string& s) {
        s.erase(0, s.find_first_not_of(' '));
        s.erase(s.find_last_not_of(' ') + 1);
      };
      trim(f0);
      trim(f1);
      if (b == std::string::npos) {
        skip(2);
        continue;
      }
    } else {
      auto f = split_ws(line);
      if (f.size() < 3) {
        skip(f.size());
        continue;
      }
      f0 = f[0];
      f1 = f[1];
      for (size_t i = 2; i < f.size(); ++i) text += (i > 2 ? " " : "") + f[i];
    }
    double s = 0, e = 0;
    GXL_CHECK(parse_time(f0, &s), path, ":", lineno, ": start time '", f0, "' is not a number");
    GXL_CHECK(parse_time(f1, &e), path, ":", lineno, ": end time '", f1, "' is not a number");
    GXL_CHECK(s >= 0, path, ":", lineno, ": negative start time ", f0);
    GXL_CHECK(e >= s, path, ":", lineno, ": end ", f1, " is before start ", f0);
    add_words(words, s, e, text);
  }
  return words;
}

std::vector<Word> read_textgrid(const std::string& path, const std::string& tier) {
  std::ifstream in(path, std::ios::binary);
  GXL_CHECK(in, "transcript: cannot open '", path, "'");
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  GXL_CHECK(!(all.size() >= 2 && (uint8_t(all[0]) == 0xFF || uint8_t(all[0]) == 0xFE)), path,
            ":1: UTF-16 TextGrid; save it as UTF-8");
  if (all.size() >= 3 && all.compare(0, 3, "\xEF\xBB\xBF") == 0) all.erase(0, 3);

  // Both Praat text formats reduce to the same value sequence once labels ("xmin =", "intervals [3]:")
  // are dropped: quoted strings, numbers and <exists>/<absent> flags.
  struct Tok {
    std::string v;
    bool str;
    int line;
  };
  std::vector<Tok> toks;
  int line = 1;
  for (size_t i = 0; i < all.size();) {
    const char c = all[i];
    if (c == '\n') {
      ++line;
      ++i;
      continue;
    }
    if (c == '"') {
      std::string s;
      const int l0 = line;
      ++i;
      for (;;) {
        GXL_CHECK(i < all.size(), path, ":", l0, ": unterminated string");
        if (all[i] == '"') {
          if (i + 1 < all.size() && all[i + 1] == '"') {
            s.push_back('"');
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        if (all[i] == '\n') ++line;
        s.push_back(all[i++]);
      }
      toks.push_back({s, true, l0});
    } else if (c == '[') {
      while (i < all.size() && all[i] != ']') ++i;
      ++i;
    } else if (c == '<') {
      size_t j = all.find('>', i);
      GXL_CHECK(j != std::string::npos, path, ":", line, ": unterminated flag");
      toks.push_back({all.substr(i, j - i + 1), false, line});
      i = j + 1;
    } else if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.') {
      size_t j = i;
      while (j < all.size() && !std::isspace(static_cast<unsigned char>(all[j]))) ++j;
      toks.push_back({all.substr(i, j - i), false, line});
      i = j;
    } else if (c == '!') {  // comment to end of line
      while (i < all.size() && all[i] != '\n') ++i;
    } else if (std::isalpha(static_cast<unsigned char>(c))) {
      while (i < all.size() && (std::isalnum(static_cast<unsigned char>(all[i])) || all[i] == '_')) ++i;
    } else {
      ++i;
    }
  }
  size_t p = 0;
  auto next = [&](const char* what) -> const Tok& {
    GXL_CHECK(p < toks.size(), path, ":", line, ": unexpected end of file, expected ", what);
    return toks[p++];
  };
  auto num = [&](const char* what) {
    const Tok& t = next(what);
    double v = 0;
    GXL_CHECK(!t.str && parse_time(t.v, &v), path, ":", t.line, ": expected ", what, " (a number), found '", t.v, "'");
    return v;
  };
  auto str = [&](const char* what) -> std::string {
    const Tok& t = next(what);
    GXL_CHECK(t.str, path, ":", t.line, ": expected ", what, " (a quoted string), found '", t.v, "'");
    return t.v;
  };
  GXL_CHECK(str("file type") == "ooTextFile", path, ":1: not a Praat text file (File type must be \"ooTextFile\")");
  GXL_CHECK(str("object class") == "TextGrid", path, ":2: object class is not \"TextGrid\"");
  num("xmin");
  num("xmax");
  const Tok& ex = next("<exists>");
  if (ex.v == "<absent>") return {};
  GXL_CHECK(ex.v == "<exists>", path, ":", ex.line, ": expected <exists>, found '", ex.v, "'");
  // Counts are checked against the tokens left (a tier takes at least 5, an item 2) before any loop or
  // conversion: a count of 1e300 is neither an int nor a reason to spin.
  const double nt = num("tier count");
  GXL_CHECK(nt >= 0 && nt == std::floor(nt) && nt <= double(toks.size() - p) / 5, path, ": tier count ", nt,
            " is not a whole number of tiers the file can hold (", toks.size() - p, " values follow)");
  const int ntiers = int(nt);
  std::vector<std::pair<std::string, std::vector<Word>>> tiers;  // interval tiers in file order
  for (int t = 0; t < ntiers; ++t) {
    const std::string cls = str("tier class");
    const std::string name = str("tier name");
    num("tier xmin");
    num("tier xmax");
    const double n = num("interval count");
    GXL_CHECK(n >= 0 && n == std::floor(n), path, ": tier '", name, "': bad interval count ", n);
    GXL_CHECK(n <= double(toks.size() - p) / 2, path, ": unexpected end of file: tier '", name, "' declares ", n,
              " items but only ", toks.size() - p, " values follow");
    std::vector<Word> words;
    for (int64_t k = 0; k < int64_t(n); ++k) {
      if (cls == "IntervalTier") {
        const int l = p < toks.size() ? toks[p].line : line;
        const double a = num("interval xmin"), b = num("interval xmax");
        const std::string text = str("interval text");
        GXL_CHECK(b >= a, path, ":", l, ": interval end ", b, " is before its start ", a);
        add_words(words, a, b, text);
      } else {
        num("point time");
        str("point mark");
      }
    }
    if (cls == "IntervalTier") tiers.emplace_back(name, std::move(words));
  }
  auto lower = [](std::string s) {
    for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  for (auto& [name, words] : tiers)
    if (tier.empty() ? lower(name) == "words" : name == tier) return words;
  GXL_CHECK(tier.empty(), path, ": no interval tier named '", tier, "'");
  return tiers.empty() ? std::vector<Word>{} : tiers.front().second;
}

std::vector<Word> read_transcript(const std::string& path, std::vector<std::string>* warnings) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".textgrid" ? read_textgrid(path) : read_tsv(path, warnings);
}

std::vector<int> align_words(const std::vector<Word>& words, int64_t frames, int fps) {
  GXL_CHECK(fps > 0 && frames >= 0, "align_words: bad frames ", frames, " or fps ", fps);
  std::vector<int> order(words.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return words[a].start < words[b].start; });
  std::vector<int> out(frames, -1);
  size_t next = 0;  // first word (in start order) not yet started
  for (int64_t k = 0; k < frames; ++k) {
    const double t = (double(k) + 0.5) / fps;
    while (next < order.size() && words[order[next]].start <= t) ++next;
    // The latest-starting word still running at t wins; words ended before t are skipped, not queued.
    for (size_t j = next; j-- > 0;) {
      const Word& w = words[order[j]];
      if (t < w.end) {
        out[k] = order[j];
        break;
      }
      if (next - j > 256) break;  // words are short; bounds the scan on pathological overlaps
    }
  }
  return out;
}

void write_tsv(const std::string& path, const std::vector<Word>& words) {
  std::string text;
  char buf[64];
  for (const auto& w : words) {
    std::snprintf(buf, sizeof buf, "%.3f\t%.3f\t", w.start, w.end);
    text += buf + w.text + "\n";
  }
  write_file_atomic(path, text, "write_tsv");
}

}  // namespace gxl

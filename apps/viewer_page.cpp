#include "apps/viewer_page.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "data/audio.h"
#include "data/forward_kinematics.h"
#include "data/transcript.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;
constexpr int kAudioRate = 16000;      // speech only: keeps a minute of audio near 2.5 MB of base64
constexpr double kSideBySide = 120.0;  // cm between figures in a row
constexpr double kFacing = 180.0;      // cm between the main agent's row and the interlocutor

std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  GXL_CHECK(f.good(), "view: cannot read ", path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 | uint32_t(uint8_t(bytes[i + 1])) << 8 | uint8_t(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += k[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

void le(std::string& s, uint32_t v, int bytes) {
  for (int b = 0; b < bytes; ++b) s += char((v >> (8 * b)) & 0xFF);
}

// 16-bit PCM mono WAV in memory.
std::string wav_bytes(const Audio& a) {
  std::string s = "RIFF";
  const uint32_t data = uint32_t(a.samples.size() * 2);
  le(s, 36 + data, 4);
  s += "WAVEfmt ";
  le(s, 16, 4);
  le(s, 1, 2);  // PCM
  le(s, 1, 2);  // mono
  le(s, uint32_t(a.sample_rate), 4);
  le(s, uint32_t(a.sample_rate * 2), 4);
  le(s, 2, 2);
  le(s, 16, 2);
  s += "data";
  le(s, data, 4);
  for (float x : a.samples) le(s, uint32_t(uint16_t(int16_t(std::lround(std::clamp(x, -1.f, 1.f) * 32767.f)))), 2);
  return s;
}

// Per motion frame, whether the speaker talks: from the words where there is a transcript, else from the audio
// level (frame RMS above 10% of the loudest frames' 99th percentile).
std::string speech_activity(const std::vector<Word>* words, const Audio* audio, int frames, int fps) {
  std::string act(size_t(frames), '0');
  if (words) {
    const std::vector<int> w = align_words(*words, frames, fps);
    for (int t = 0; t < frames; ++t) act[size_t(t)] = w[size_t(t)] >= 0 ? '1' : '0';
    return act;
  }
  if (!audio || audio->samples.empty()) return act;
  std::vector<double> rms(size_t(frames), 0.0);
  for (int t = 0; t < frames; ++t) {
    const size_t a = size_t(double(t) / fps * audio->sample_rate), b = size_t(double(t + 1) / fps * audio->sample_rate);
    double s = 0;
    size_t n = 0;
    for (size_t i = a; i < b && i < audio->samples.size(); ++i, ++n) s += double(audio->samples[i]) * audio->samples[i];
    rms[size_t(t)] = n ? std::sqrt(s / double(n)) : 0.0;
  }
  std::vector<double> sorted = rms;
  std::sort(sorted.begin(), sorted.end());
  const double thr = std::max(1e-3, 0.1 * sorted[size_t(0.99 * double(sorted.size() - 1))]);
  for (int t = 0; t < frames; ++t) act[size_t(t)] = rms[size_t(t)] > thr ? '1' : '0';
  return act;
}

bool side_token(const std::string& name, const char* word, char letter) {
  std::string l = name;
  for (auto& c : l) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (l.find(word) != std::string::npos) return true;
  std::string tok;
  std::istringstream s(l);
  while (std::getline(s, tok, '_'))
    if (tok.size() == 1 && tok[0] == letter) return true;
  return false;
}

// "</" never appears inside the inlined JSON or script, so neither can close its <script> element.
std::string script_safe(std::string s) {
  for (size_t p = 0; (p = s.find("</", p)) != std::string::npos; p += 3) s.replace(p, 2, "<\\/");
  return s;
}

std::string js_module_url(std::string code) {
  // three.module.js imports its core by a relative path, which a data: URL cannot resolve: use the import map.
  for (const char* rel : {"'./three.core.js'", "\"./three.core.js\""})
    for (size_t p = 0; (p = code.find(rel, p)) != std::string::npos;) code.replace(p, std::strlen(rel), "'three/core'");
  return "data:text/javascript;base64," + base64(code);
}

void write_atomic(const std::string& path, const std::string& text) { write_file_atomic(path, text, "view"); }
}  // namespace

std::string viewer_dir() {
  const char* env = std::getenv("GXL_VIEWER_DIR");
  const fs::path dir = env && *env ? fs::path(env) : fs::path(GXL_SOURCE_DIR) / "viewer";
  const fs::path three = dir / "node_modules" / "three" / "build" / "three.module.js";
  GXL_CHECK(fs::exists(dir / "page.js"), "view: viewer script ", (dir / "page.js").string(),
            " not found (set GXL_VIEWER_DIR to the viewer/ folder of a GestureXL checkout)");
  GXL_CHECK(fs::exists(three), "view: three.js not found at ", three.string(),
            " (run scripts/install-deps.sh, which runs npm ci in viewer/)");
  return dir.string();
}

std::string bvh_for_three(const Bvh& b) {
  Bvh c = b;
  for (auto& n : c.nodes) {
    for (auto ch : n.channels)
      if (is_position(ch)) n.offset[channel_axis(ch)] = 0.0;  // the loader adds the channel to this
    for (auto& ch : n.name)
      if (std::isspace(static_cast<unsigned char>(ch))) ch = '_';  // the loader keeps one token as the name
  }
  return format_bvh(c);
}

double facing_yaw(const Bvh& b) {
  const std::vector<Vec3> p = fk_bvh_frame(b, 0);
  double sum[2][2] = {{0, 0}, {0, 0}};  // [left, right][x, z]
  int count[2] = {0, 0};
  for (size_t n = 0; n < b.nodes.size(); ++n) {
    const std::string& name = b.nodes[n].end_site ? b.nodes[size_t(b.nodes[n].parent)].name : b.nodes[n].name;
    const bool left = side_token(name, "left", 'l'), right = side_token(name, "right", 'r');
    if (left == right) continue;
    const int k = left ? 0 : 1;
    ++count[k];
    sum[k][0] += p[n][0];
    sum[k][1] += p[n][2];
  }
  if (!count[0] || !count[1]) return 0.0;
  // lateral = mean(left) - mean(right); facing +Z with +Y up puts the left side at +X, so the heading is
  // lateral x up = (-lz, 0, lx), and the yaw turns it onto +Z.
  const double lx = sum[0][0] / count[0] - sum[1][0] / count[1], lz = sum[0][1] / count[0] - sum[1][1] / count[1];
  return -std::atan2(-lz, lx);
}

std::string viewer_html(const ViewerInputs& in, const std::string& dir) {
  int inters = 0;
  for (const auto& f : in.figures) inters += f.role == FigureRole::Interlocutor;
  GXL_CHECK(!in.figures.empty() && in.figures[0].role == FigureRole::Main,
            "view: the first figure must be the main agent");
  GXL_CHECK(inters <= 1, "view: at most one interlocutor");

  nlohmann::json data;
  data["title"] = in.title;
  int frames = 0, fps = 30;
  int row = 0, in_row = 0;
  for (const auto& f : in.figures) in_row += f.role != FigureRole::Interlocutor;
  for (const auto& f : in.figures) {
    const Bvh b = read_bvh(f.bvh);
    GXL_CHECK(b.num_frames > 0, "view: ", f.bvh, " has no frames");
    if (&f == &in.figures[0]) fps = b.fps();
    frames = std::max(frames, b.num_frames);
    Placement p;
    const Vec3 r = fk_bvh_frame(b, 0)[0];
    p.cx = r[0];
    p.cz = r[2];
    p.yaw = facing_yaw(b);
    if (f.role == FigureRole::Interlocutor) {
      p.yaw += M_PI;
      p.z = kFacing;
    } else {
      p.x = (row++ - 0.5 * (in_row - 1)) * kSideBySide;
    }
    nlohmann::json j;
    j["label"] = f.label;
    j["role"] = f.role == FigureRole::Main ? "main" : f.role == FigureRole::Interlocutor ? "interlocutor" : "compare";
    j["speaker"] = f.role == FigureRole::Interlocutor ? 1 : 0;
    j["bvh"] = bvh_for_three(b);
    j["place"] = {{"cx", p.cx}, {"cz", p.cz}, {"yaw", p.yaw}, {"x", p.x}, {"z", p.z}};
    j["frames"] = b.num_frames;
    j["frameTime"] = b.frame_time;
    data["figures"].push_back(j);
  }
  data["fps"] = fps;
  data["frames"] = frames;
  data["speakers"] = nlohmann::json::array();
  for (const ViewerSpeaker* s : {&in.main_speech, &in.inter_speech}) {
    nlohmann::json j;
    j["name"] = s->name;
    std::vector<Word> words;
    Audio audio;
    if (!s->transcript.empty()) words = read_transcript(s->transcript);
    if (!s->audio.empty()) audio = read_audio_at(s->audio, kAudioRate);
    j["words"] = nlohmann::json::array();
    for (const auto& w : words) j["words"].push_back({w.start, w.end, w.text});
    j["audio"] = s->audio.empty() ? nlohmann::json(nullptr)
                                  : nlohmann::json("data:audio/wav;base64," + base64(wav_bytes(audio)));
    j["audioSeconds"] = audio.seconds();
    j["active"] =
        speech_activity(s->transcript.empty() ? nullptr : &words, s->audio.empty() ? nullptr : &audio, frames, fps);
    data["speakers"].push_back(j);
  }

  const fs::path three = fs::path(dir) / "node_modules" / "three";
  nlohmann::json imports;
  imports["three"] = js_module_url(read_text((three / "build" / "three.module.js").string()));
  imports["three/core"] = js_module_url(read_text((three / "build" / "three.core.js").string()));
  imports["three/addons/loaders/BVHLoader.js"] =
      js_module_url(read_text((three / "examples" / "jsm" / "loaders" / "BVHLoader.js").string()));
  imports["three/addons/controls/OrbitControls.js"] =
      js_module_url(read_text((three / "examples" / "jsm" / "controls" / "OrbitControls.js").string()));
  std::string html = read_text((fs::path(dir) / "page.html").string());
  auto put = [&](const std::string& key, const std::string& value) {
    const size_t p = html.find(key);
    GXL_CHECK(p != std::string::npos, "view: ", dir, "/page.html has no ", key);
    html.replace(p, key.size(), value);
  };
  // Last placeholder first: each find() then meets the template's placeholder before any inserted text.
  put("@PAGE_JS@", script_safe(read_text((fs::path(dir) / "page.js").string())));
  put("@DATA@", script_safe(data.dump()));
  put("@IMPORTMAP@", script_safe(nlohmann::json{{"imports", imports}}.dump()));
  std::string title;
  for (char c : in.title) title += c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c);
  put("@TITLE@", title);
  return html;
}

void write_viewer_page(const ViewerInputs& in, const std::string& out) {
  GXL_CHECK(!fs::is_directory(out), "view: --out '", out, "' is a folder, expected a file name");
  GXL_CHECK(fs::is_directory(fs::absolute(out).parent_path()), "view: --out '", out, "': folder does not exist");
  for (const auto& f : in.figures) check_not_same_file(out, f.bvh);
  for (const auto* s : {&in.main_speech, &in.inter_speech})
    for (const auto& p : {s->audio, s->transcript})
      if (!p.empty()) check_not_same_file(out, p);
  write_atomic(out, viewer_html(in, viewer_dir()));
}

}  // namespace gxl::app

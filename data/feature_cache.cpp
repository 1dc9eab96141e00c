#include "data/feature_cache.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <unordered_set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/utf8.h"
#include "data/audio.h"
#include "data/audio_features.h"
#include "data/bvh.h"
#include "data/genea_dataset.h"
#include "data/motion_target.h"
#include "data/npy.h"
#include "data/skeleton.h"
#include "data/transcript.h"
#include "data/word_vectors.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace gxl {
namespace {

constexpr int kManifestFormat = 1;

void write_json_atomic(const fs::path& p, const json& j) {
  std::string text;
  try {
    text = j.dump(1) + "\n";
  } catch (const nlohmann::json::exception& e) {  // the only way dump fails: a string that is not UTF-8
    fail("cache: '", p.string(), "': a name is not valid UTF-8 (", e.what(), ")");
  }
  write_file_atomic(p.string(), text, "cache");
}

std::string hms(double s) {
  char b[32];
  const long t = long(s + 0.5);
  std::snprintf(b, sizeof b, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

// One output file to (re)compute: its key records everything it depends on.
struct Job {
  std::string rel;  // relative to the cache dir
  std::string key;
  std::function<void(const std::string& path)> make;
};

}  // namespace

std::string file_checksum(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  GXL_CHECK(in, "cache: cannot read '", path, "'");
  uint64_t h = 1469598103934665603ull;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), buf.size());
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      h ^= uint8_t(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

FeatureCache load_cache(const std::string& dir) {
  const fs::path mp = fs::path(dir) / "manifest.json";
  std::ifstream in(mp);
  GXL_CHECK(in, "cache: no manifest at '", mp.string(), "' (run gesturexl prepare first)");
  json m;
  try {
    in >> m;
  } catch (const std::exception& e) {
    fail("cache: '", mp.string(), "' is not valid JSON: ", e.what());
  }
  auto field = [&](const json& j, const char* k, const std::string& where) -> const json& {
    GXL_CHECK(j.contains(k), "cache: '", mp.string(), "': missing field '", where, k, "'");
    return j.at(k);
  };
  GXL_CHECK(field(m, "format", "").get<int>() == kManifestFormat, "cache: '", mp.string(), "': field 'format' is ",
            m["format"].dump(), ", expected ", kManifestFormat);
  FeatureCache c;
  c.dir = dir;
  const json& cfg = field(m, "config", "");
  c.audio_dim = field(cfg, "audio_dim", "config.").get<int>();
  c.text_dim = field(cfg, "text_dim", "config.").get<int>();
  c.pose_dim = field(cfg, "pose_dim", "config.").get<int>();
  c.speakers = field(m, "speakers", "").get<std::vector<std::string>>();
  c.skeletons = m.value("skeletons", json::object());
  c.target = cfg.value("target", std::string("paper"));
  parse_target_mode(c.target, "cache: '" + mp.string() + "': config.target");
  c.moving_channels = cfg.value("moving_channels", json::array());
  for (const json& s : field(m, "sessions", "")) {
    CachedSession cs;
    cs.split = field(s, "split", "sessions[].").get<std::string>();
    cs.name = field(s, "name", "sessions[].").get<std::string>();
    cs.frames = field(s, "frames", "sessions[].").get<int64_t>();
    auto path = [&](const char* k) {
      const std::string r = s.value(k, std::string());
      return r.empty() ? r : (fs::path(dir) / r).string();
    };
    cs.main_audio = path("main_audio");
    cs.main_text = path("main_text");
    cs.inter_audio = path("inter_audio");
    cs.inter_text = path("inter_text");
    cs.main_target = path("main_target");
    cs.main_speaker = field(s, "main_speaker", "sessions[].").get<int>();
    cs.inter_speaker = field(s, "inter_speaker", "sessions[].").get<int>();
    cs.main_fingers = s.value("main_fingers", true);
    GXL_CHECK(cs.main_speaker >= 0 && cs.main_speaker < int(c.speakers.size()) && cs.inter_speaker >= 0 &&
                  cs.inter_speaker < int(c.speakers.size()),
              "cache: '", mp.string(), "': session ", cs.name, ": speaker index outside 0..", c.speakers.size() - 1);
    c.sessions.push_back(std::move(cs));
  }
  return c;
}

PrepareReport prepare_cache(const PrepareOptions& opt, const std::function<void(const std::string&)>& log) {
  PrepareReport rep;
  const bool moving_mode = parse_target_mode(opt.target, "prepare --target") == TargetMode::Moving;
  const GeneaDataset ds = scan_genea(opt.data);
  for (const auto& n : ds.notes) log("note: " + n);
  for (const auto& s : ds.skipped) {
    rep.skipped.push_back(s);
    log("skipped " + s);
  }
  GXL_CHECK(!ds.sessions.empty(), "prepare: no usable session in '", opt.data, "'");
  GXL_CHECK(!opt.vectors.empty(), "prepare: --vectors MODEL is required for the text features");
  fs::create_directories(opt.out);
  const fs::path mp = fs::path(opt.out) / "manifest.json";
  json old;
  if (fs::exists(mp)) {
    try {
      std::ifstream in(mp);
      in >> old;
    } catch (...) {
      old = json();  // unreadable manifest: recompute everything
    }
  }
  const json old_outputs = old.is_object() ? old.value("outputs", json::object()) : json::object();

  // Word vectors are identified by path, size and mtime: hashing a 7 GB model on every run would
  // cost more than the extraction it guards.
  GXL_CHECK(fs::exists(opt.vectors), "prepare: word vectors '", opt.vectors, "' not found");
  const json vinfo = {{"path", fs::absolute(opt.vectors).string()},
                      {"size", fs::file_size(opt.vectors)},
                      {"mtime", (long long)fs::last_write_time(opt.vectors).time_since_epoch().count()}};
  const std::string vkey = vinfo.dump();
  const std::string akey = std::string(kAudioFeatureVersion) + "@" + std::to_string(opt.fps);

  std::map<std::string, std::string> sum;  // path -> checksum, each source read once
  auto ck = [&](const std::string& p) {
    auto it = sum.find(p);
    return it != sum.end() ? it->second : (sum[p] = file_checksum(p));
  };

  // Word vectors load lazily, once, and only with the words of the transcripts that need them.
  std::unique_ptr<WordVectors> wv;
  std::vector<std::string> text_sources;
  auto vectors = [&]() -> const WordVectors& {
    if (!wv) {
      std::unordered_set<std::string> words;
      for (const auto& t : text_sources)
        for (const auto& w : read_transcript(t, &rep.warnings)) words.insert(w.text);
      log("loading word vectors " + opt.vectors);
      wv = WordVectors::load(opt.vectors, &words);
    }
    return *wv;
  };
  int text_dim = old.is_object() && old.contains("config") ? old["config"].value("text_dim", 0) : 0;
  if (old.is_object() && old.contains("config") && old["config"].value("vectors", json()).dump() != vinfo.dump())
    text_dim = 0;

  json sessions = json::array();
  json skeletons = json::object();
  std::vector<Job> jobs;
  int pose_dim = 0;
  // Sessions whose sources are unchanged reuse the old frame count, skeleton and pose size, so a
  // rerun does not parse every BVH again.
  std::map<std::string, json> old_sessions;
  if (old.is_object() && old.contains("sessions"))
    for (const auto& js : old["sessions"]) old_sessions[js.value("split", "") + "/" + js.value("name", "")] = js;
  const json old_skeletons = old.is_object() ? old.value("skeletons", json::object()) : json::object();
  const int old_pose = old.is_object() && old.contains("config") ? old["config"].value("pose_dim", 0) : 0;
  // Moving mode: joint names of the first skeleton, the trn union of moving channels, the target jobs.
  std::vector<std::string> joint_names;
  std::vector<TargetChannel> moving;
  std::vector<size_t> target_jobs;
  int joints = 0;
  auto layout = std::make_shared<TargetLayout>();  // filled after the scan; paper mode leaves it empty
  for (const auto& s : ds.sessions) {
    const std::string base = s.split + "/" + s.name;
    json src = json::object();
    for (const auto& p : {s.main.wav, s.main.tsv, s.inter.wav, s.inter.tsv, s.main.bvh})
      if (!p.empty()) src[fs::relative(p, opt.data).string()] = ck(p);
    // Frame count: main-agent motion when present, else the main-agent audio.
    int64_t T = 0;
    std::string tkey;
    const std::string sid = (s.main.speaker_id < 10 ? "0" : "") + std::to_string(s.main.speaker_id);
    auto prev = old_sessions.find(base);
    const bool same = prev != old_sessions.end() && prev->second.value("sources", json()) == src &&
                      (s.main.bvh.empty() || (old_pose > 0 && old_skeletons.contains(sid))) &&
                      (!moving_mode || s.main.bvh.empty() || prev->second.contains("moving"));
    json session_moving;
    if (same) {
      T = prev->second.value("frames", int64_t(0));
      if (!s.main.bvh.empty()) {
        if (!skeletons.contains(sid)) skeletons[sid] = old_skeletons[sid];
        pose_dim = target_dim(int(skeletons[sid].at("names").size()));  // moving mode adds K after the scan
        if (joint_names.empty()) joint_names = skeletons[sid].at("names").get<std::vector<std::string>>();
        joints = int(joint_names.size());
        if (moving_mode) session_moving = prev->second["moving"];
      }
    }
    if (!s.main.bvh.empty()) {
      const std::string bsum = ck(s.main.bvh);
      if (!same) {
        Bvh bvh = read_bvh(s.main.bvh);
        T = bvh.num_frames;
        GXL_CHECK(bvh.fps() == opt.fps, "prepare: '", s.main.bvh, "' is ", bvh.fps(), " fps, the cache uses ", opt.fps);
        if (!skeletons.contains(sid)) skeletons[sid] = skeleton_to_json(skeleton_from_bvh(bvh));
        pose_dim = target_dim(bvh.num_joints());
        joints = bvh.num_joints();
        if (joint_names.empty()) joint_names = skeleton_from_bvh(bvh).names;
        if (moving_mode) session_moving = target_channels_to_json(moving_channels(bvh), skeleton_from_bvh(bvh).names);
      }
      if (moving_mode && s.split == "trn")
        moving = merge_channels(moving, target_channels_from_json(session_moving, joint_names, s.main.bvh));
      tkey = "target-v1|" + bsum;
      target_jobs.push_back(jobs.size());
      const std::string bpath = s.main.bvh;
      jobs.push_back({base + "_main_target.npy", tkey, [bpath, layout](const std::string& out) {
                        MotionTarget t = extract_target(read_bvh(bpath), *layout);
                        write_npy(out, {t.frames, t.dim}, t.data.data());
                      }});
    } else if (!same) {
      const Audio a = read_audio(s.main.wav);
      T = frames_in(int64_t(a.samples.size()), a.sample_rate, opt.fps);
    }
    if (T <= 0) {
      rep.skipped.push_back(base + ": zero frames");
      log("skipped " + base + ": zero frames");
      continue;
    }
    const std::string tlen = std::to_string(T);
    for (const auto& [role, st] : {std::pair<std::string, const GeneaStream*>{"main", &s.main}, {"inter", &s.inter}}) {
      const std::string wav = st->wav, tsv = st->tsv;
      const int fps = opt.fps;
      jobs.push_back({base + "_" + role + "_audio.npy", akey + "|" + tlen + "|" + ck(wav),
                      [wav, T, fps, &rep, base, role = role](const std::string& out) {
                        const Audio a = read_audio_at(wav, kFeatureRate);
                        const int64_t have = frames_in(int64_t(a.samples.size()), kFeatureRate, fps);
                        if (have + 1 < T || have > T + 1)
                          rep.warnings.push_back(base + " " + role + ": audio has " + std::to_string(have) +
                                                 " frames, motion " + std::to_string(T) + " (padded/cut to motion)");
                        auto f = compute_audio_features(a.samples, T, fps);
                        write_npy(out, {T, audio_feature_dim()}, f.data());
                      }});
      text_sources.push_back(tsv);
      jobs.push_back({base + "_" + role + "_text.npy", "text-v1|" + vkey + "|" + tlen + "|" + ck(tsv),
                      [tsv, T, fps, &vectors, &text_dim](const std::string& out) {
                        const WordVectors& v = vectors();
                        text_dim = v.dim();
                        std::vector<std::string> again;  // said once, when the words were collected
                        auto f = text_features(read_transcript(tsv, &again), T, v, fps);
                        write_npy(out, {T, int64_t(v.dim())}, f.data());
                      }});
    }
    json js = {{"split", s.split},
               {"name", s.name},
               {"frames", T},
               {"main_speaker", ds.speaker_index(s.main.speaker_id)},
               {"inter_speaker", ds.speaker_index(s.inter.speaker_id)},
               {"main_speaker_id", s.main.speaker_id},
               {"inter_speaker_id", s.inter.speaker_id},
               {"main_fingers", s.main.fingers},
               {"inter_fingers", s.inter.fingers},
               {"main_audio", base + "_main_audio.npy"},
               {"main_text", base + "_main_text.npy"},
               {"inter_audio", base + "_inter_audio.npy"},
               {"inter_text", base + "_inter_text.npy"},
               {"main_target", s.main.bvh.empty() ? "" : base + "_main_target.npy"}};
    js["sources"] = src;
    if (moving_mode && !session_moving.is_null()) js["moving"] = session_moving;
    sessions.push_back(js);
  }
  // Moving mode: every target carries the trn union of moving channels, so the key names the layout.
  json moving_json;
  if (moving_mode) {
    moving_json = target_channels_to_json(moving, joint_names);
    layout->moving = moving;
    if (pose_dim > 0) pose_dim = layout->dim(joints);
    for (size_t i : target_jobs) jobs[i].key += "|moving=" + moving_json.dump();
  }

  json speakers = json::array();
  for (int id : ds.speaker_ids) speakers.push_back((id < 10 ? "0" : "") + std::to_string(id));
  json outputs = json::object();
  auto manifest = [&]() {
    json m{{"format", kManifestFormat},
           {"config",
            {{"fps", opt.fps},
             {"sample_rate", kFeatureRate},
             {"audio_features", kAudioFeatureVersion},
             {"audio_dim", audio_feature_dim()},
             {"text_dim", text_dim},
             {"pose_dim", pose_dim},
             {"vectors", vinfo}}},
           {"dataset", fs::absolute(opt.data).string()},
           {"speakers", speakers},
           {"skeletons", skeletons},
           {"sessions", sessions},
           {"outputs", outputs}};
    if (moving_mode) {
      m["config"]["target"] = "moving";
      m["config"]["moving_channels"] = moving_json;
    }
    return m;
  };

  std::vector<const Job*> todo;
  for (const auto& j : jobs) {
    const fs::path p = fs::path(opt.out) / j.rel;
    if (fs::exists(p) && old_outputs.value(j.rel, std::string()) == j.key) {
      outputs[j.rel] = j.key;
      ++rep.kept;
    } else {
      todo.push_back(&j);
    }
  }
  if (todo.empty()) {
    // Keep the manifest in step even when only session metadata could have moved.
    if (!old.is_object() || manifest().dump() != old.dump()) write_json_atomic(mp, manifest());
    log("cache is up to date: " + std::to_string(rep.kept) + " files, nothing to do");
    return rep;
  }
  log(std::to_string(todo.size()) + " of " + std::to_string(jobs.size()) + " files to extract");
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < todo.size(); ++i) {
    const fs::path p = fs::path(opt.out) / todo[i]->rel;
    fs::create_directories(p.parent_path());
    todo[i]->make(p.string());  // write_npy is atomic: an interrupt leaves no half file
    outputs[todo[i]->rel] = todo[i]->key;
    ++rep.computed;
    write_json_atomic(mp, manifest());
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double eta = el / double(i + 1) * double(todo.size() - i - 1);
    const int w = 30, fill = int(w * (i + 1) / todo.size());
    log(std::string(opt.progress_tty ? "\r" : "") + "[" + std::string(fill, '#') + std::string(w - fill, '-') + "] " +
        std::to_string(i + 1) + "/" + std::to_string(todo.size()) + " elapsed " + hms(el) + " ETA " + hms(eta) + " " +
        todo[i]->rel);
  }
  for (const auto& w : rep.warnings) log("warning: " + w);
  return rep;
}

}  // namespace gxl

#include "apps/training_data.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/bvh.h"
#include "data/feature_cache.h"
#include "data/motion_target.h"
#include "data/npy.h"

namespace fs = std::filesystem;

namespace gxl::app {

namespace {

std::vector<float> load_matrix(const std::string& path, int64_t frames, int64_t dim) {
  NpyArray a = read_npy(path);
  GXL_CHECK(a.shape.size() == 2 && a.shape[0] == frames && a.shape[1] == dim, path, ": expected shape [", frames, ", ",
            dim, "], got ",
            a.shape.size() == 2 ? std::to_string(a.shape[0]) + "x" + std::to_string(a.shape[1]) : "other");
  for (size_t i = 0; i < a.data.size(); ++i)
    GXL_CHECK(std::isfinite(a.data[i]), path, ": non-finite value at row ", i / size_t(dim), ", column ",
              i % size_t(dim));
  return std::move(a.data);
}

TrainingSession load_session(const CachedSession& c, const FeatureCache& fc) {
  TrainingSession s;
  s.name = c.name;
  s.frames = c.frames;
  s.main_speaker = c.main_speaker;
  s.inter_speaker = c.inter_speaker;
  s.fingers = c.main_fingers;
  s.ma = load_matrix(c.main_audio, c.frames, fc.audio_dim);
  s.mt = load_matrix(c.main_text, c.frames, fc.text_dim);
  s.ia = load_matrix(c.inter_audio, c.frames, fc.audio_dim);
  s.it = load_matrix(c.inter_text, c.frames, fc.text_dim);
  s.target = load_matrix(c.main_target, c.frames, fc.pose_dim);
  return s;
}

// The cache folder: `data` itself, or RUN/cache prepared from the dataset folder `data`.
std::string feature_cache(const std::string& data, const std::string& vectors, const std::string& run,
                          const std::function<void(const std::string&)>& log, const std::string& target) {
  if (fs::exists(fs::path(data) / "manifest.json")) return data;
  GXL_CHECK(fs::is_directory(data), "train: --data '", data, "' is neither a feature cache nor a dataset folder");
  GXL_CHECK(!vectors.empty(),
            "train: --data is a dataset folder; pass --vectors MODEL to extract text features "
            "(or run gesturexl prepare first)");
  PrepareOptions po;
  po.data = data;
  po.out = (fs::path(run) / "cache").string();
  po.vectors = vectors;
  po.target = target;
  log("preparing feature cache " + po.out);
  PrepareReport rep = prepare_cache(po, [&](const std::string&) {});
  log("prepare: " + std::to_string(rep.computed) + " files extracted, " + std::to_string(rep.kept) + " up to date");
  for (const auto& s : rep.skipped) log("skipped: " + s);
  return po.out;
}

// First frame of the first training session's main-agent BVH in `dataset`, or "".
std::string bvh_template(const FeatureCache& fc, const std::string& dataset) {
  for (const auto& c : fc.sessions) {
    if (c.split != "trn" || c.main_target.empty()) continue;
    fs::path bvh = fs::path(dataset) / c.split / "main-agent" / "bvh" / (c.name + "_main-agent.bvh");
    if (fs::exists(bvh)) {
      Bvh b = read_bvh(bvh.string());
      b.num_frames = 1;
      b.motion.resize(size_t(b.num_channels));
      b.warnings.clear();
      return format_bvh(b);
    }
  }
  return "";
}

}  // namespace

TrainingData load_training_data(const std::string& data, const std::string& vectors, const std::string& run,
                                const std::function<void(const std::string&)>& log, const std::string& target) {
  TrainingData d;
  d.cache_dir = feature_cache(data, vectors, run, log, target);
  const FeatureCache fc = load_cache(d.cache_dir);
  d.target = fc.target;
  GXL_CHECK(fc.target == target, "train: the cache ", d.cache_dir, " holds the '", fc.target,
            "' target, the config asks for '", target, "' (gesturexl prepare --target ", target, ")");
  d.audio_dim = fc.audio_dim;
  d.text_dim = fc.text_dim;
  d.pose_dim = fc.pose_dim;
  d.speakers = fc.speakers;
  for (const auto& c : fc.sessions) {
    if (c.split == "trn" && !c.main_target.empty()) d.trn.push_back(load_session(c, fc));
    if (c.split == "val" && !c.main_target.empty()) d.val.push_back(load_session(c, fc));
  }
  GXL_CHECK(!d.trn.empty(), "train: no training sessions with motion in ", d.cache_dir);
  for (const auto& s : d.trn) (s.fingers ? d.frames_with_fingers : d.frames_without_fingers) += s.frames;
  log("fingers: " + std::to_string(d.frames_with_fingers) + " training frames with finger capture, " +
      std::to_string(d.frames_without_fingers) + " without (their finger joints are left out of the loss)");

  NormAccumulator pose{static_cast<int>(d.pose_dim)}, audio{static_cast<int>(d.audio_dim)};
  for (const auto& s : d.trn) {
    pose.add(s.target.data(), size_t(s.frames));
    audio.add(s.ma.data(), size_t(s.frames));
    audio.add(s.ia.data(), size_t(s.frames));
  }
  d.pose_stats = pose.finish();
  d.audio_stats = audio.finish();
  for (auto* set : {&d.trn, &d.val})
    for (auto& s : *set) {
      d.pose_stats.standardise(s.target.data(), size_t(s.frames));
      d.audio_stats.standardise(s.ma.data(), size_t(s.frames));
      d.audio_stats.standardise(s.ia.data(), size_t(s.frames));
    }

  d.skeletons.resize(fc.speakers.size());
  d.skeletons_json = nlohmann::json::object();
  for (size_t i = 0; i < fc.speakers.size(); ++i)
    if (fc.skeletons.contains(fc.speakers[i])) {
      d.skeletons[i] = skeleton_from_json(fc.skeletons[fc.speakers[i]]);
      for (const auto& ch : target_channels_from_json(fc.moving_channels, d.skeletons[i].names,
                                                      d.cache_dir + "/manifest.json: config.moving_channels"))
        d.skeletons[i].moving.push_back({ch.joint, ch.axis});
      d.skeletons[i].validate();
      d.skeletons_json[fc.speakers[i]] = skeleton_to_json(d.skeletons[i]);
    }
  for (auto* set : {&d.trn, &d.val})
    for (const auto& s : *set)
      GXL_CHECK(d.skeletons_json.contains(fc.speakers[size_t(s.main_speaker)]), "train: no skeleton for speaker ",
                fc.speakers[size_t(s.main_speaker)], " (session ", s.name, ")");

  const nlohmann::json manifest = nlohmann::json::parse(std::ifstream(fs::path(d.cache_dir) / "manifest.json"));
  d.features_json = manifest["config"];
  d.bvh_template = bvh_template(fc, manifest.value("dataset", std::string()));
  return d;
}

}  // namespace gxl::app

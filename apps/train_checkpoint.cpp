#include "apps/train_checkpoint.h"

#include "apps/memory_sidecar.h"

#include <filesystem>
#include <map>

#include "core/safetensors.h"
#include "nn/checkpoint.h"

namespace fs = std::filesystem;

namespace gxl::app {

namespace {

void save_memory(const std::string& path, const Memory<float>& mem) {
  std::vector<SafetensorsTensorRef> t;
  for (size_t s = 0; s < mem.slots.size(); ++s)
    t.push_back({"memory." + std::to_string(s), {mem.lanes, mem.mem_len, mem.d}, mem.slots[s].data()});
  std::vector<float> counts(mem.count.begin(), mem.count.end());
  t.push_back({"memory.count", {mem.lanes}, counts.data()});
  write_safetensors(path, t, {});
}

void load_memory(const std::string& path, Memory<float>& mem) {
  SafetensorsFile f = SafetensorsFile::open(path);
  for (size_t s = 0; s < mem.slots.size(); ++s) {
    const std::string key = "memory." + std::to_string(s);
    GXL_CHECK(f.entry(key).numel() == int64_t(mem.slots[s].size()), path, ": ", key, " has the wrong size");
    f.read_f32(key, mem.slots[s].data());
  }
  std::vector<float> c = f.read_f32("memory.count");
  restore_lane_counts(mem, c, path);
}

}  // namespace

void save_train_checkpoint(const std::string& path, const std::string& run_dir, const ModelConfig& cfg,
                           const ParamStore<float>& params, const TrainingData& data, TrainState state,
                           const ResumeParts* resume) {
  const fs::path run = run_dir;
  state.memory.clear();
  if (resume && state.step_in_epoch > 0) {  // at an epoch start every lane's memory is empty anyway
    state.memory = "memory-step" + std::to_string(state.global_step) + ".safetensors";
    save_memory((run / state.memory).string(), *resume->mem);
  }
  std::map<std::string, std::string> meta = {
      {"gesturexl.norm_stats", norm_stats_to_json(data.pose_stats).dump()},
      {"gesturexl.audio_norm", norm_stats_to_json(data.audio_stats).dump()},
      {"gesturexl.speakers", nlohmann::json(data.speakers).dump()},
      {"gesturexl.skeletons", data.skeletons_json.dump()},
      {"gesturexl.features", data.features_json.dump()},
      {"gesturexl.train_state", train_state_to_json(state).dump()},
  };
  if (!data.bvh_template.empty()) meta["gesturexl.bvh_template"] = data.bvh_template;
  save_checkpoint(path, cfg, params, meta, resume ? resume->adam : nullptr);
  if (resume)  // drop sidecars no checkpoint points to any more
    for (const auto& e : fs::directory_iterator(run)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("memory-step", 0) == 0 && n != state.memory) fs::remove(e.path());
    }
}

TrainState resume_train_checkpoint(const std::string& path, const std::string& run_dir, const ModelConfig& cfg,
                                   ParamStore<float>& params, const ResumeParts& into, uint64_t seed) {
  GXL_CHECK(fs::exists(path), "train --resume: no checkpoint ", path);
  std::map<std::string, std::string> meta;
  load_checkpoint(path, cfg, params, into.adam, &meta);
  GXL_CHECK(meta.contains("gesturexl.train_state"), path, ": no gesturexl.train_state; not a training checkpoint");
  const TrainState st = train_state_from_json(nlohmann::json::parse(meta.at("gesturexl.train_state")), path);
  GXL_CHECK(st.lanes == into.mem->lanes && st.seed == seed, "train --resume: the checkpoint was made with lanes ",
            st.lanes, " and seed ", st.seed, "; pass the same --lanes and --seed");
  if (!st.memory.empty()) load_memory((fs::path(run_dir) / st.memory).string(), *into.mem);
  return st;
}

}  // namespace gxl::app

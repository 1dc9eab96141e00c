// gesturexl info: what a checkpoint holds - config, parameter count, training state, speakers, feature
// settings - from its header alone (no tensor data is read, so a 330 MB checkpoint answers instantly).
#include <cstdio>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "apps/args.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "data/bvh.h"
#include "data/motion_target.h"
#include "nn/checkpoint.h"
#include "nn/config.h"

namespace gxl::app {

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

std::string group_digits(long long v) {
  std::string s = std::to_string(v), o;
  for (size_t i = 0; i < s.size(); ++i) {
    if (i && (s.size() - i) % 3 == 0) o += ',';
    o += s[i];
  }
  return o;
}

json parse_meta(const SafetensorsFile& f, const std::string& key) {
  auto it = f.metadata().find(key);
  if (it == f.metadata().end()) return json();
  try {
    return json::parse(it->second);
  } catch (const std::exception& e) {
    fail("checkpoint '", f.path(), "': metadata \"", key, "\" is not valid JSON: ", e.what());
  }
}
}  // namespace

int cmd_info(int argc, char** argv) {
  Args a("info", {{"--json", false, "print the parsed metadata as one JSON object instead of text"}}, argc, argv, 2);
  if (a.help() || argc <= 2) {
    std::printf("%s", a.usage("CHECKPOINT",
                              "  gesturexl info runs/model.safetensors\n"
                              "  gesturexl info runs/model.safetensors --json | jq .train_state\n")
                          .c_str());
    return a.help() ? 0 : 2;
  }
  GXL_CHECK(a.positional().size() == 1, "info: expected exactly one CHECKPOINT, got ", a.positional().size(),
            " arguments (see gesturexl info --help)");
  const std::string path = a.positional()[0];
  GXL_CHECK(fs::exists(path), "info: checkpoint '", path, "' not found");
  GXL_CHECK(fs::is_regular_file(path), "info: '", path, "' is not a file");
  const CheckpointInfo info = read_checkpoint_info(path);
  // The header's shapes give the count; optimizer.* tensors are not parameters.
  const SafetensorsFile f = SafetensorsFile::open(path);
  long long params = 0;
  for (const auto& name : info.tensors) params += f.entry(name).numel();
  const ModelConfig& mc = info.config;
  const json cfg = mc.to_json();
  const json state = parse_meta(f, "gesturexl.train_state");
  const json speakers = parse_meta(f, "gesturexl.speakers");
  const json skeletons = parse_meta(f, "gesturexl.skeletons");
  const json features = parse_meta(f, "gesturexl.features");
  const json norm = parse_meta(f, "gesturexl.norm_stats");

  if (a.has("--json")) {
    json o = {{"file", path},
              {"tensors", info.tensors.size()},
              {"has_optimizer", info.has_optimizer},
              {"parameters", params},
              {"config", cfg},
              {"train_state", state},
              {"speakers", speakers},
              {"features", features}};
    std::printf("%s\n", o.dump(2).c_str());
    return 0;
  }
  std::printf("file:        %s (%s bytes)\n", path.c_str(), group_digits((long long)fs::file_size(path)).c_str());
  std::printf("parameters:  %s in %zu tensors%s\n", group_digits(params).c_str(), info.tensors.size(),
              info.has_optimizer ? " (+ AdamW state: resumable)" : "");
  std::printf("config:      d_model %lld, %lld heads x %lld, d_inner %lld, %lld self + %lld cross layers\n",
              (long long)mc.d_model, (long long)mc.n_head, (long long)mc.d_head, (long long)mc.d_inner,
              (long long)mc.n_self, (long long)mc.n_cross);
  std::printf("             seg_len %lld, mem_len %lld, dropout %g, dropatt %g\n", (long long)mc.seg_len,
              (long long)mc.mem_len, mc.dropout, mc.dropatt);
  std::printf("             inputs: speaker %lld x %lld, audio %lld, text %lld -> pose %lld\n",
              (long long)mc.n_speakers, (long long)mc.speaker_dim, (long long)mc.audio_dim, (long long)mc.text_dim,
              (long long)mc.pose_dim);
  if (state.is_object()) {
    // The headline numbers first, then any other scalar the trainer recorded; lists only by length.
    auto val = [&](const char* k) {
      if (!state.contains(k)) return std::string("-");
      const json& v = state[k];
      return v.is_null() ? std::string("-") : v.is_string() ? v.get<std::string>() : v.dump();
    };
    std::printf("training:    epoch %s, step %s (%s in this epoch), best val %s, lr %s\n", val("epoch").c_str(),
                val("global_step").c_str(), val("step_in_epoch").c_str(), val("best_val").c_str(), val("lr").c_str());
    std::string more;
    for (auto& [k, v] : state.items()) {
      if (k == "epoch" || k == "global_step" || k == "step_in_epoch" || k == "best_val" || k == "lr") continue;
      more += " " + k + " " +
              (v.is_array()    ? "[" + std::to_string(v.size()) + " values]"
               : v.is_string() ? v.get<std::string>()
                               : v.dump());
    }
    if (!more.empty()) std::printf("            %s\n", more.c_str());
  } else {
    std::printf("training:    (no gesturexl.train_state)\n");
  }
  if (speakers.is_array()) {
    std::printf("speakers:    %zu (dense index: dataset id%s)\n", speakers.size(),
                skeletons.is_object() ? ", * = skeleton stored" : "");
    std::string line = "            ";
    for (size_t i = 0; i < speakers.size(); ++i) {
      const std::string id = speakers[i].is_string() ? speakers[i].get<std::string>() : speakers[i].dump();
      line += " " + std::to_string(i) + ":" + id + (skeletons.is_object() && skeletons.contains(id) ? "*" : "");
    }
    std::printf("%s\n", line.c_str());
  } else {
    std::printf("speakers:    (no gesturexl.speakers)\n");
  }
  if (features.is_object()) {
    std::string vec = "?";
    if (features.contains("vectors") && features["vectors"].is_object())
      vec = features["vectors"].value("path", std::string("?"));
    std::printf("features:    %s fps, audio %s (%s), text dim %s, vectors %s\n",
                features.contains("fps") ? features["fps"].dump().c_str() : "?",
                features.contains("audio_features") ? features["audio_features"].get<std::string>().c_str() : "?",
                features.contains("audio_dim") ? features["audio_dim"].dump().c_str() : "?",
                features.contains("text_dim") ? features["text_dim"].dump().c_str() : "?", vec.c_str());
  }
  if (norm.is_object() && norm.contains("mean") && norm["mean"].is_array())
    std::printf("norm stats:  %zu dims\n", norm["mean"].size());
  auto tpl = f.metadata().find("gesturexl.bvh_template");
  if (tpl != f.metadata().end()) {
    const Bvh b = parse_bvh(tpl->second, path + ":gesturexl.bvh_template");
    std::printf("output BVH:  %d joints, %d channels per frame, %d fps (pose dim %d)\n", b.num_joints(), b.num_channels,
                b.fps(), target_dim(b.num_joints()));
  }
  for (const auto& [k, v] : f.metadata())
    if (k.rfind("gesturexl.", 0) != 0) std::printf("metadata:    %s = %.80s\n", k.c_str(), v.c_str());
  return 0;
}

}  // namespace gxl::app

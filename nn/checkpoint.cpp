#include "nn/checkpoint.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/safetensors.h"

namespace gxl {

namespace {

const std::string kOptPrefix = "optimizer.";
const std::string kExpAvg = "optimizer.exp_avg.";
const std::string kExpAvgSq = "optimizer.exp_avg_sq.";

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }

ModelConfig config_of(const SafetensorsFile& f) {
  auto it = f.metadata().find(kCheckpointConfigKey);
  GXL_CHECK(it != f.metadata().end(), f.path(), ": not a GestureXL checkpoint: no __metadata__ key '",
            kCheckpointConfigKey, "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(it->second);
  } catch (const std::exception& e) {
    fail(f.path(), ": metadata '", kCheckpointConfigKey, "' is not valid JSON: ", e.what());
  }
  return ModelConfig::from_json(j, f.path() + " metadata '" + kCheckpointConfigKey + "'");
}

// A tensor of the file that must be F32 of `shape`.
void check_tensor(const SafetensorsFile& f, const std::string& key, const Shape& shape, const char* what) {
  GXL_CHECK(f.contains(key), f.path(), ": missing ", what, " tensor '", key, "' (expected shape ", shape.str(), ")");
  const SafetensorsEntry& e = f.entry(key);
  GXL_CHECK(e.dtype == "F32", f.path(), ": tensor '", key, "' has dtype ", e.dtype, ", expected F32");
  GXL_CHECK(e.shape == shape.vec(), f.path(), ": tensor '", key, "' has shape ", nlohmann::json(e.shape).dump(),
            ", expected ", shape.str());
}

// The shapes that pin every size of the config, checked before a model of that size is built: a stored
// config claiming d_model = d_inner = 65536 next to small tensors fails here, not in a 32 GB allocation.
void check_config_shapes(const SafetensorsFile& f, const ModelConfig& c) {
  const int64_t d = c.d_model, hd = c.hd();
  check_tensor(f, "r_w_bias", Shape{c.n_head, c.d_head}, "model");
  check_tensor(f, "speaker_embedding.weight", Shape{c.n_speakers, c.speaker_dim}, "model");
  check_tensor(f, "feature_embedding.weight", Shape{d, c.input_dim()}, "model");
  check_tensor(f, "decoder.weight", Shape{c.pose_dim, d}, "model");
  for (int64_t l = 0; l < c.n_self + c.n_cross; ++l) {
    const std::string p =
        (l < c.n_self ? "encoder_layers." + std::to_string(l) : "decoder_layers." + std::to_string(l - c.n_self));
    check_tensor(f, p + ".dec_attn.o_net.weight", Shape{d, hd}, "model");
    check_tensor(f, p + ".pos_ff.CoreNet.0.weight", Shape{c.d_inner, d}, "model");
    check_tensor(f, p + ".pos_ff.CoreNet.3.weight", Shape{d, c.d_inner}, "model");
  }
}

}  // namespace

void save_checkpoint(const std::string& path, const ModelConfig& config, const ParamStore<float>& store,
                     const std::map<std::string, std::string>& extra_metadata, const AdamW<float>* opt) {
  config.validate();
  GXL_CHECK(store.allocated(), "save_checkpoint: '", path, "': the parameter store is not allocated");
  std::map<std::string, std::string> meta = extra_metadata;
  for (const char* k : {kCheckpointConfigKey, kCheckpointOptimizerKey})
    GXL_CHECK(!meta.count(k), "save_checkpoint: '", path, "': extra metadata may not set the reserved key '", k, "'");
  meta[kCheckpointConfigKey] = config.to_json().dump();

  std::vector<SafetensorsTensorRef> tensors;
  for (int i = 0; i < store.size(); ++i) {
    const auto& e = store.entry(i);
    GXL_CHECK(!starts_with(e.name, kOptPrefix), "save_checkpoint: '", path, "': parameter '", e.name,
              "' collides with the optimizer.* namespace");
    tensors.push_back({e.name, e.shape.vec(), store.value(i)});
  }
  if (opt) {
    GXL_CHECK(&opt->store() == &store, "save_checkpoint: '", path,
              "': the optimizer belongs to another parameter store");
    nlohmann::json steps = nlohmann::json::object();
    for (int i = 0; i < store.size(); ++i) {
      const auto& e = store.entry(i);
      tensors.push_back({kExpAvg + e.name, e.shape.vec(), opt->exp_avg(i)});
      tensors.push_back({kExpAvgSq + e.name, e.shape.vec(), opt->exp_avg_sq(i)});
      steps[e.name] = opt->step_count(i);
    }
    const AdamWOptions& o = opt->options();
    meta[kCheckpointOptimizerKey] = nlohmann::json{
        {"lr", o.lr},    {"beta1", o.beta1}, {"beta2", o.beta2}, {"eps", o.eps}, {"weight_decay", o.weight_decay},
        {"steps", steps}}.dump();
  }
  write_safetensors(path, tensors, meta);
}

CheckpointInfo read_checkpoint_info(const std::string& path) {
  const SafetensorsFile f = SafetensorsFile::open(path);
  CheckpointInfo info;
  info.config = config_of(f);
  check_config_shapes(f, info.config);
  info.metadata = f.metadata();
  info.has_optimizer = f.metadata().count(kCheckpointOptimizerKey) != 0;
  for (const auto& [name, e] : f.entries())
    if (!starts_with(name, kOptPrefix)) info.tensors.push_back(name);
  return info;
}

void load_checkpoint(const std::string& path, const ModelConfig& expected, ParamStore<float>& into, AdamW<float>* opt,
                     std::map<std::string, std::string>* metadata_out) {
  GXL_CHECK(into.allocated(), "load_checkpoint: '", path, "': the parameter store is not allocated");
  GXL_CHECK(!opt || &opt->store() == &into, "load_checkpoint: '", path,
            "': the optimizer belongs to another parameter store");
  const SafetensorsFile f = SafetensorsFile::open(path);

  const ModelConfig got = config_of(f);
  const nlohmann::json want_j = expected.to_json(), got_j = got.to_json();
  if (want_j != got_j) {
    std::string diff;
    for (auto it = want_j.begin(); it != want_j.end(); ++it)
      if (got_j[it.key()] != it.value())
        diff += " " + it.key() + " (file " + got_j[it.key()].dump() + ", expected " + it.value().dump() + ")";
    fail(path, ": checkpoint config does not match the model:", diff);
  }

  // Validate every tensor before touching the store.
  for (int i = 0; i < into.size(); ++i) check_tensor(f, into.entry(i).name, into.entry(i).shape, "model");
  for (const auto& [name, e] : f.entries()) {
    if (starts_with(name, kOptPrefix)) {
      if (!opt) continue;
      std::string param;
      if (starts_with(name, kExpAvgSq))
        param = name.substr(kExpAvgSq.size());
      else if (starts_with(name, kExpAvg))
        param = name.substr(kExpAvg.size());
      GXL_CHECK(!param.empty() && into.find(param) >= 0, path, ": unexpected optimizer tensor '", name,
                "' (no such parameter in the model)");
      continue;
    }
    GXL_CHECK(into.find(name) >= 0, path, ": unexpected tensor '", name, "' (not a parameter of the model)");
  }

  std::vector<int64_t> steps;
  if (opt) {
    auto it = f.metadata().find(kCheckpointOptimizerKey);
    GXL_CHECK(it != f.metadata().end(), path, ": no optimizer state (metadata '", kCheckpointOptimizerKey,
              "' missing) but one was asked for");
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(it->second);
    } catch (const std::exception& e) {
      fail(path, ": metadata '", kCheckpointOptimizerKey, "' is not valid JSON: ", e.what());
    }
    GXL_CHECK(j.is_object() && j.contains("steps") && j["steps"].is_object(), path, ": metadata '",
              kCheckpointOptimizerKey, "' must be an object with a 'steps' object");
    const nlohmann::json& js = j["steps"];
    for (auto s = js.begin(); s != js.end(); ++s)
      GXL_CHECK(into.find(s.key()) >= 0, path, ": metadata '", kCheckpointOptimizerKey, "' has a step count for '",
                s.key(), "', which is not a parameter of the model");
    for (int i = 0; i < into.size(); ++i) {
      const auto& e = into.entry(i);
      check_tensor(f, kExpAvg + e.name, e.shape, "optimizer");
      check_tensor(f, kExpAvgSq + e.name, e.shape, "optimizer");
      GXL_CHECK(js.contains(e.name), path, ": metadata '", kCheckpointOptimizerKey, "' has no step count for '", e.name,
                "'");
      const nlohmann::json& t = js[e.name];
      GXL_CHECK(t.is_number_integer() && t.get<int64_t>() >= 0, path, ": metadata '", kCheckpointOptimizerKey,
                "' step count for '", e.name, "' must be a non-negative integer, got ", t.dump());
      steps.push_back(t.get<int64_t>());
    }
  }

  // Optimizer state goes through a staging copy so that it lands all at once or not at all.
  AdamW<float>::State st;
  if (opt) {
    st.steps = steps;
    st.exp_avg.assign(size_t(into.numel()), 0.0f);
    st.exp_avg_sq.assign(size_t(into.numel()), 0.0f);
    for (int i = 0; i < into.size(); ++i) {
      const auto& e = into.entry(i);
      f.read_f32(kExpAvg + e.name, st.exp_avg.data() + e.offset);
      f.read_f32(kExpAvgSq + e.name, st.exp_avg_sq.data() + e.offset);
    }
  }
  for (int i = 0; i < into.size(); ++i) {
    f.read_f32(into.entry(i).name, into.value(i));
    const float* v = into.value(i);
    for (int64_t k = 0; k < into.entry(i).shape.numel(); ++k)
      GXL_CHECK(std::isfinite(v[k]), path, ": tensor '", into.entry(i).name, "' holds a non-finite value (", v[k],
                ") at index ", k);
  }
  for (size_t k = 0; k < st.exp_avg.size(); ++k)
    GXL_CHECK(std::isfinite(st.exp_avg[k]) && std::isfinite(st.exp_avg_sq[k]), path,
              ": optimizer state holds a non-finite value at index ", k);
  if (opt) opt->import_state(st);
  if (metadata_out) *metadata_out = f.metadata();
}

}  // namespace gxl

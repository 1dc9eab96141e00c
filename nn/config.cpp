#include "nn/config.h"

#include <fstream>
#include <set>

#include "core/error.h"

namespace gxl {

namespace {
const char* kIntKeys[] = {"d_model", "n_head",      "d_head",     "d_inner",   "n_self",   "n_cross", "mem_len",
                          "seg_len", "speaker_dim", "n_speakers", "audio_dim", "text_dim", "pose_dim"};
const char* kRealKeys[] = {"dropout", "dropatt"};
constexpr int64_t kMaxConfigSize = int64_t(1) << 20;
constexpr int64_t kMaxParams = int64_t(1) << 28;

int64_t* int_field(ModelConfig& c, const std::string& k) {
  if (k == "d_model") return &c.d_model;
  if (k == "n_head") return &c.n_head;
  if (k == "d_head") return &c.d_head;
  if (k == "d_inner") return &c.d_inner;
  if (k == "n_self") return &c.n_self;
  if (k == "n_cross") return &c.n_cross;
  if (k == "mem_len") return &c.mem_len;
  if (k == "seg_len") return &c.seg_len;
  if (k == "speaker_dim") return &c.speaker_dim;
  if (k == "n_speakers") return &c.n_speakers;
  if (k == "audio_dim") return &c.audio_dim;
  if (k == "text_dim") return &c.text_dim;
  return &c.pose_dim;
}
}  // namespace

void ModelConfig::validate() const {
  auto pos = [](const char* k, int64_t v) { GXL_CHECK(v > 0, "config: ", k, " must be positive, got ", v); };
  pos("d_model", d_model);
  pos("n_head", n_head);
  pos("d_head", d_head);
  pos("d_inner", d_inner);
  pos("seg_len", seg_len);
  pos("n_speakers", n_speakers);
  pos("pose_dim", pose_dim);
  GXL_CHECK(d_model % 2 == 0, "config: d_model must be even (sin/cos halves), got ", d_model);
  GXL_CHECK(n_self >= 1, "config: n_self must be at least 1, got ", n_self);
  GXL_CHECK(n_cross >= 0, "config: n_cross must be >= 0, got ", n_cross);
  GXL_CHECK(mem_len >= 0, "config: mem_len must be >= 0, got ", mem_len);
  GXL_CHECK(speaker_dim >= 0 && audio_dim >= 0 && text_dim >= 0 && input_dim() > 0,
            "config: speaker_dim, audio_dim, text_dim must be >= 0 and not all 0");
  GXL_CHECK(dropout >= 0 && dropout < 1, "config: dropout must be in [0, 1), got ", dropout);
  GXL_CHECK(dropatt >= 0 && dropatt < 1, "config: dropatt must be in [0, 1), got ", dropatt);
  GXL_CHECK(target == "paper" || target == "moving", "config: target must be \"paper\" or \"moving\", got \"", target,
            "\"");
  // Bounded before anything is allocated: a few bytes of JSON must not ask for gigabytes, and no product of
  // two sizes may overflow int64. Every size stays below 2^20; the parameters below 2^28 (1 GB of float,
  // about 3 times the paper configuration).
  ModelConfig c = *this;
  for (const char* k : kIntKeys) {
    const int64_t v = *int_field(c, k);
    GXL_CHECK(v <= kMaxConfigSize, "config: ", k, " is ", v, ", more than the limit ", kMaxConfigSize);
  }
  const double params = approx_params();
  GXL_CHECK(params <= double(kMaxParams), "config: about ", params, " parameters (d_model ", d_model, ", d_inner ",
            d_inner, ", n_head x d_head ", n_head * d_head, ", ", n_self + n_cross, " layers), more than the limit ",
            kMaxParams);
}

double ModelConfig::approx_params() const {
  const double d = double(d_model), hd = double(n_head) * double(d_head), layers = double(n_self + n_cross);
  // per layer: attention in/out/r projections (~5 d x HD) and the feed-forward's two d x d_inner matrices
  return layers * (5 * d * hd + 2 * d * double(d_inner)) + double(input_dim()) * d + d * double(pose_dim) +
         double(n_speakers) * double(speaker_dim);
}

nlohmann::json ModelConfig::to_json() const {
  nlohmann::json j;
  ModelConfig c = *this;
  for (const char* k : kIntKeys) j[k] = *int_field(c, k);
  j["dropout"] = dropout;
  j["dropatt"] = dropatt;
  if (target != "paper") j["target"] = target;
  return j;
}

ModelConfig ModelConfig::from_json(const nlohmann::json& j, const std::string& source) {
  GXL_CHECK(j.is_object(), source, ": config must be a JSON object");
  ModelConfig c;
  std::set<std::string> known;
  for (const char* k : kIntKeys) {
    known.insert(k);
    GXL_CHECK(j.contains(k), source, ": missing config key '", k, "'");
    GXL_CHECK(j[k].is_number_integer(), source, ": config key '", k, "' must be an integer, got ", j[k].dump());
    *int_field(c, k) = j[k].get<int64_t>();
  }
  for (const char* k : kRealKeys) {
    known.insert(k);
    GXL_CHECK(j.contains(k), source, ": missing config key '", k, "'");
    GXL_CHECK(j[k].is_number(), source, ": config key '", k, "' must be a number, got ", j[k].dump());
  }
  c.dropout = j["dropout"].get<double>();
  c.dropatt = j["dropatt"].get<double>();
  known.insert("target");
  if (j.contains("target")) {
    GXL_CHECK(j["target"].is_string(), source, ": config key 'target' must be \"paper\" or \"moving\", got ",
              j["target"].dump());
    c.target = j["target"].get<std::string>();
  }
  for (auto it = j.begin(); it != j.end(); ++it)
    GXL_CHECK(known.count(it.key()), source, ": unknown config key '", it.key(), "'");
  try {
    c.validate();
  } catch (const Error& e) {
    fail(source, ": ", e.what());
  }
  return c;
}

ModelConfig ModelConfig::load(const std::string& path) {
  std::ifstream f(path);
  GXL_CHECK(f.good(), "config: cannot open '", path, "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    fail(path, ": invalid JSON: ", e.what());
  }
  return from_json(j, path);
}

}  // namespace gxl

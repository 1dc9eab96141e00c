#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/param_store.h"
#include "core/safetensors.h"
#include "core/tape.h"
#include "nn/adamw.h"
#include "nn/checkpoint.h"
#include "nn/config.h"

using namespace gxl;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

// The tiny config of scripts/make_safetensors_fixture.py.
ModelConfig tiny_config() {
  ModelConfig c;
  c.d_model = 8;
  c.n_head = 2;
  c.d_head = 4;
  c.d_inner = 16;
  c.n_self = 1;
  c.n_cross = 1;
  c.dropout = 0.1;
  c.dropatt = 0.0;
  c.mem_len = 4;
  c.seg_len = 4;
  c.speaker_dim = 2;
  c.n_speakers = 2;
  c.audio_dim = 3;
  c.text_dim = 2;
  c.pose_dim = 9;
  return c;
}

// Every docs/model-spec.md §5 key, in section 5 order, declared by hand (independent of nn/model.h).
void declare_spec(ParamStore<float>& s, const ModelConfig& c) {
  const int64_t d = c.d_model, hd = c.hd(), di = c.d_inner;
  s.add("r_w_bias", Shape{c.n_head, c.d_head});
  s.add("r_r_bias", Shape{c.n_head, c.d_head});
  s.add("speaker_embedding.weight", Shape{c.n_speakers, c.speaker_dim});
  s.add("feature_embedding.weight", Shape{d, c.input_dim()});
  s.add("feature_embedding.bias", Shape{d});
  auto tail = [&](const std::string& p) {
    s.add(p + "dec_attn.r_net.weight", Shape{hd, d});
    s.add(p + "dec_attn.o_net.weight", Shape{d, hd});
    s.add(p + "dec_attn.layer_norm.weight", Shape{d});
    s.add(p + "dec_attn.layer_norm.bias", Shape{d});
    s.add(p + "pos_ff.CoreNet.0.weight", Shape{di, d});
    s.add(p + "pos_ff.CoreNet.0.bias", Shape{di});
    s.add(p + "pos_ff.CoreNet.3.weight", Shape{d, di});
    s.add(p + "pos_ff.CoreNet.3.bias", Shape{d});
    s.add(p + "pos_ff.layer_norm.weight", Shape{d});
    s.add(p + "pos_ff.layer_norm.bias", Shape{d});
  };
  for (int64_t l = 0; l < c.n_self; ++l) {
    const std::string p = "encoder_layers." + std::to_string(l) + ".";
    s.add(p + "dec_attn.qkv_net.weight", Shape{3 * hd, d});
    tail(p);
  }
  for (int64_t j = 0; j < c.n_cross; ++j) {
    const std::string p = "decoder_layers." + std::to_string(j) + ".";
    s.add(p + "dec_attn.q_net.weight", Shape{hd, d});
    s.add(p + "dec_attn.kv_net.weight", Shape{2 * hd, d});
    tail(p);
  }
  s.add("decoder.weight", Shape{c.pose_dim, d});
  s.add("decoder.bias", Shape{c.pose_dim});
  s.allocate();
}

// The fixture's element j of the k-th tensor (same formula as the script; exact in float).
float fixture_value(int64_t k, int64_t j) { return float(double((k * 7919 + j * 104729) % 2001 - 1000) / 1024.0); }

fs::path fresh_dir(const std::string& tag) {
  std::random_device rd;
  fs::path d = fs::temp_directory_path() / ("gxl_ckpt_" + tag + "_" + std::to_string(rd()));
  fs::create_directories(d);
  return d;
}

void fill(ParamStore<float>& s, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd;
  for (int i = 0; i < s.size(); ++i)
    for (int64_t k = 0; k < s.entry(i).shape.numel(); ++k) s.value(i)[k] = nd(rng);
}

// One training-like step: gradients for every parameter but `skip` (through the tape), then AdamW.
void train_step(ParamStore<float>& s, AdamW<float>& opt, uint32_t seed, int skip) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> nd;
  s.zero_grad();
  for (int i = 0; i < s.size(); ++i) {
    if (i == skip) continue;
    std::vector<float> g(size_t(s.entry(i).shape.numel()));
    for (float& x : g) x = nd(rng);
    Tape<float> tape;
    tape.backward(s.var(tape, i), g.data());
  }
  opt.step();
}

// A raw safetensors file with any dtype, for the malformed-checkpoint cases our writer cannot make.
struct RawTensor {
  std::string name, dtype;
  std::vector<int64_t> shape;
  std::vector<char> bytes;
};
void write_raw(const fs::path& p, const std::vector<RawTensor>& ts, const std::map<std::string, std::string>& meta) {
  nlohmann::json h;
  uint64_t off = 0;
  for (const auto& t : ts) {
    h[t.name] = {{"dtype", t.dtype}, {"shape", t.shape}, {"data_offsets", {off, off + t.bytes.size()}}};
    off += t.bytes.size();
  }
  h["__metadata__"] = meta;
  std::string text = h.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::ofstream out(p, std::ios::binary);
  const uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out.put(char(uint8_t(n >> (8 * i))));
  out << text;
  for (const auto& t : ts) out.write(t.bytes.data(), std::streamsize(t.bytes.size()));
}

// The tensors of a store as raw F32 tensors (to be edited), plus the checkpoint metadata.
std::vector<RawTensor> raw_of(const ParamStore<float>& s) {
  std::vector<RawTensor> out;
  for (int i = 0; i < s.size(); ++i) {
    RawTensor t{s.entry(i).name, "F32", s.entry(i).shape.vec(), {}};
    t.bytes.resize(size_t(s.entry(i).shape.numel()) * 4);
    std::memcpy(t.bytes.data(), s.value(i), t.bytes.size());
    out.push_back(std::move(t));
  }
  return out;
}

}  // namespace

TEST_CASE("checkpoint: numpy-written fixture with every section 5 key loads with exact values", "[checkpoint]") {
  const std::string path = std::string(GXL_TESTDATA) + "/safetensors/tiny_model.safetensors";
  const ModelConfig cfg = tiny_config();
  ParamStore<float> s;
  declare_spec(s, cfg);
  REQUIRE(s.size() == 5 + 11 + 12 + 2);

  const CheckpointInfo info = read_checkpoint_info(path);
  CHECK(info.config.to_json() == cfg.to_json());
  CHECK_FALSE(info.has_optimizer);
  CHECK(info.tensors.size() == size_t(s.size()));
  CHECK(info.metadata.at("format") == "pt");

  std::map<std::string, std::string> meta;
  load_checkpoint(path, cfg, s, nullptr, &meta);
  CHECK(meta.at("format") == "pt");
  CHECK(meta.count(kCheckpointConfigKey) == 1);
  int64_t bad = 0, total = 0;
  for (int k = 0; k < s.size(); ++k)
    for (int64_t j = 0; j < s.entry(k).shape.numel(); ++j, ++total)
      if (s.value(k)[j] != fixture_value(k, j)) ++bad;
  CHECK(bad == 0);
  int64_t in_file = 0;
  const SafetensorsFile file = SafetensorsFile::open(path);
  for (const auto& [name, e] : file.entries()) in_file += e.numel();
  CHECK(total == in_file);  // every element of the file was compared
  // Spot values straight from the formula, so a wrong layout could not pass by symmetry.
  const int dec = s.find("decoder.bias");
  REQUIRE(dec == s.size() - 1);
  CHECK(s.value(dec)[8] == float(double((29 * 7919 + 8 * 104729) % 2001 - 1000) / 1024.0));
  CHECK(s.value(s.find("r_w_bias"))[0] == -1000.0f / 1024.0f);
}

TEST_CASE("checkpoint: save/load round trip with metadata and optimizer resumes bit-identically", "[checkpoint]") {
  const fs::path dir = fresh_dir("rt");
  const std::string path = (dir / "ck.safetensors").string();
  const ModelConfig cfg = tiny_config();
  ParamStore<float> a;
  declare_spec(a, cfg);
  fill(a, 7);
  AdamWOptions o;
  o.lr = 1e-3;
  AdamW<float> oa(a, o);
  train_step(a, oa, 1, -1);
  train_step(a, oa, 2, 3);  // parameter 3 skipped: its step count stays 1
  const std::map<std::string, std::string> extra = {{"gesturexl.norm_stats", "{\"mean\": [1, 2]}"},
                                                    {"gesturexl.train_state", "{\"epoch\": 3}"}};
  save_checkpoint(path, cfg, a, extra, &oa);
  const std::vector<float> saved(a.values(), a.values() + a.numel());
  CHECK_FALSE(fs::exists(path + ".tmp"));

  const CheckpointInfo info = read_checkpoint_info(path);
  CHECK(info.has_optimizer);
  CHECK(info.tensors.size() == size_t(a.size()));
  CHECK(info.metadata.at("gesturexl.norm_stats") == extra.at("gesturexl.norm_stats"));
  CHECK(info.metadata.at("gesturexl.train_state") == extra.at("gesturexl.train_state"));
  CHECK(info.config.to_json() == cfg.to_json());

  ParamStore<float> b;
  declare_spec(b, cfg);
  AdamW<float> ob(b, o);
  std::map<std::string, std::string> meta;
  load_checkpoint(path, cfg, b, &ob, &meta);
  CHECK(meta.at("gesturexl.train_state") == "{\"epoch\": 3}");
  CHECK(std::memcmp(a.values(), b.values(), sizeof(float) * size_t(a.numel())) == 0);
  for (int i = 0; i < a.size(); ++i) {
    const size_t n = size_t(a.entry(i).shape.numel());
    CHECK(ob.step_count(i) == oa.step_count(i));
    CHECK(std::memcmp(oa.exp_avg(i), ob.exp_avg(i), 4 * n) == 0);
    CHECK(std::memcmp(oa.exp_avg_sq(i), ob.exp_avg_sq(i), 4 * n) == 0);
  }
  CHECK(ob.step_count(3) == 1);
  CHECK(ob.step_count(0) == 2);

  // The resumed run continues exactly as the original one.
  train_step(a, oa, 3, -1);
  train_step(b, ob, 3, -1);
  CHECK(std::memcmp(a.values(), b.values(), sizeof(float) * size_t(a.numel())) == 0);

  // Without an optimizer the optimizer.* tensors are simply ignored.
  ParamStore<float> c;
  declare_spec(c, cfg);
  load_checkpoint(path, cfg, c);
  CHECK(std::memcmp(c.values(), saved.data(), sizeof(float) * saved.size()) == 0);
  fs::remove_all(dir);
}

TEST_CASE("checkpoint: invalid checkpoints are errors naming the key, and leave the store alone", "[checkpoint]") {
  const fs::path dir = fresh_dir("bad");
  const ModelConfig cfg = tiny_config();
  const std::string cfg_json = cfg.to_json().dump();
  ParamStore<float> src;
  declare_spec(src, cfg);
  fill(src, 11);
  ParamStore<float> dst;
  declare_spec(dst, cfg);
  fill(dst, 12);
  const std::vector<float> before(dst.values(), dst.values() + dst.numel());
  auto expect_error = [&](const std::string& name, const std::vector<RawTensor>& ts,
                          const std::map<std::string, std::string>& meta, const std::string& needle,
                          AdamW<float>* opt = nullptr) {
    const fs::path p = dir / name;
    write_raw(p, ts, meta);
    try {
      load_checkpoint(p.string(), cfg, dst, opt);
      FAIL("no error for " << name);
    } catch (const Error& e) {
      CHECK_THAT(std::string(e.what()), Contains(name) && Contains(needle));
    }
    CHECK(std::memcmp(before.data(), dst.values(), 4 * before.size()) == 0);
  };
  const std::map<std::string, std::string> meta = {{kCheckpointConfigKey, cfg_json}};
  {
    // Sanity: the unmodified raw file loads, so each case below fails for its one change.
    write_raw(dir / "good.st", raw_of(src), meta);
    ParamStore<float> t;
    declare_spec(t, cfg);
    REQUIRE_NOTHROW(load_checkpoint((dir / "good.st").string(), cfg, t));
    CHECK(std::memcmp(t.values(), src.values(), 4 * size_t(src.numel())) == 0);
  }
  {
    auto ts = raw_of(src);
    ts.erase(ts.begin() + 4);  // feature_embedding.bias
    expect_error("missing.st", ts, meta, "missing model tensor 'feature_embedding.bias'");
  }
  {
    auto ts = raw_of(src);
    ts.push_back({"encoder_layers.1.pos_ff.CoreNet.0.bias", "F32", {16}, std::vector<char>(64)});
    expect_error("extra.st", ts, meta, "unexpected tensor 'encoder_layers.1.pos_ff.CoreNet.0.bias'");
  }
  {
    auto ts = raw_of(src);
    ts.back().shape = {3, 3};  // decoder.bias [9] stored as [3, 3]
    expect_error("shape.st", ts, meta, "'decoder.bias' has shape [3,3], expected [9]");
  }
  {
    auto ts = raw_of(src);
    ts[0].dtype = "F64";  // r_w_bias [2, 4] as F64: 64 bytes
    ts[0].bytes.resize(64);
    expect_error("dtype.st", ts, meta, "'r_w_bias' has dtype F64, expected F32");
  }
  {
    ModelConfig other = cfg;
    other.d_inner = 32;
    expect_error("config.st", raw_of(src), {{kCheckpointConfigKey, other.to_json().dump()}},
                 "d_inner (file 32, expected 16)");
  }
  expect_error("noconfig.st", raw_of(src), {{"format", "pt"}}, "'gesturexl.config'");
  expect_error("badconfig.st", raw_of(src), {{kCheckpointConfigKey, "{\"d_model\": 8"}}, "not valid JSON");
  {
    AdamW<float> opt(dst);
    expect_error("noopt.st", raw_of(src), meta, "no optimizer state", &opt);
    // Optimizer metadata present but one exp_avg_sq tensor missing.
    auto ts = raw_of(src);
    nlohmann::json steps;
    for (int i = 0; i < src.size(); ++i) {
      const auto& e = src.entry(i);
      const size_t bytes = size_t(e.shape.numel()) * 4;
      ts.push_back({"optimizer.exp_avg." + e.name, "F32", e.shape.vec(), std::vector<char>(bytes)});
      if (e.name != "decoder.weight")
        ts.push_back({"optimizer.exp_avg_sq." + e.name, "F32", e.shape.vec(), std::vector<char>(bytes)});
      steps[e.name] = 1;
    }
    std::map<std::string, std::string> m2 = meta;
    m2[kCheckpointOptimizerKey] = nlohmann::json{{"steps", steps}}.dump();
    expect_error("optmissing.st", ts, m2, "missing optimizer tensor 'optimizer.exp_avg_sq.decoder.weight'", &opt);
    ts.push_back({"optimizer.exp_avg.nope", "F32", {1}, std::vector<char>(4)});
    expect_error("optextra.st", ts, m2, "unexpected optimizer tensor 'optimizer.exp_avg.nope'", &opt);
    CHECK(opt.step_count(0) == 0);
  }
  {
    // Truncated: a good checkpoint with its last bytes cut off.
    const fs::path p = dir / "trunc.st";
    save_checkpoint(p.string(), cfg, src);
    fs::resize_file(p, fs::file_size(p) - 6);
    try {
      load_checkpoint(p.string(), cfg, dst);
      FAIL("no error for a truncated checkpoint");
    } catch (const Error& e) {
      CHECK_THAT(std::string(e.what()), Contains("trunc.st") && Contains("truncated"));
    }
    CHECK(std::memcmp(before.data(), dst.values(), 4 * before.size()) == 0);
  }
  // Save refuses reserved metadata keys and a foreign optimizer, and writes nothing.
  const std::string out = (dir / "out.st").string();
  CHECK_THROWS_WITH(save_checkpoint(out, cfg, src, {{kCheckpointConfigKey, "x"}}), Contains("reserved"));
  AdamW<float> foreign(dst);
  CHECK_THROWS_WITH(save_checkpoint(out, cfg, src, {}, &foreign), Contains("another parameter store"));
  CHECK_FALSE(fs::exists(out));
  CHECK_FALSE(fs::exists(out + ".tmp"));
  fs::remove_all(dir);
}

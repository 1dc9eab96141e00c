// The GestureXL model: parameter count, initialisation, gradient checks of every layer and of the whole
// model across memory states, lane independence, and a golden output.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "core/gradcheck.h"
#include "nn/inference.h"
#include "nn/model.h"

using namespace gxl;

namespace {
ModelConfig tiny(int64_t n_self = 2, int64_t n_cross = 2) {
  ModelConfig c;
  c.d_model = 8;
  c.n_head = 2;
  c.d_head = 3;
  c.d_inner = 12;
  c.n_self = n_self;
  c.n_cross = n_cross;
  c.dropout = 0.2;
  c.dropatt = 0.1;
  c.mem_len = 6;
  c.seg_len = 3;
  c.speaker_dim = 2;
  c.n_speakers = 3;
  c.audio_dim = 4;
  c.text_dim = 3;
  c.pose_dim = 5;
  return c;
}

template <class T>
struct Feed {  // random per-frame features for B lanes and S segments of Q frames
  int64_t B, Q, S;
  std::vector<T> ma, mt, ia, it;
  Feed(const ModelConfig& c, int64_t B_, int64_t Q_, int64_t S_, uint64_t seed) : B(B_), Q(Q_), S(S_) {
    Rng r(seed);
    auto fill = [&](std::vector<T>& v, int64_t dim) {
      v.resize(size_t(S * B * Q * dim));
      for (auto& x : v) x = T(r.uniform(-1, 1));
    };
    fill(ma, c.audio_dim);
    fill(mt, c.text_dim);
    fill(ia, c.audio_dim);
    fill(it, c.text_dim);
  }
  SegmentInput<T> seg(const ModelConfig& c, int64_t s, std::vector<int64_t> ms, std::vector<int64_t> is) const {
    SegmentInput<T> in;
    in.lanes = B;
    in.frames = Q;
    in.main_audio = ma.data() + s * B * Q * c.audio_dim;
    in.main_text = mt.data() + s * B * Q * c.text_dim;
    in.inter_audio = ia.data() + s * B * Q * c.audio_dim;
    in.inter_text = it.data() + s * B * Q * c.text_dim;
    in.main_speaker = ms;
    in.inter_speaker = is;
    return in;
  }
};
}  // namespace

TEST_CASE("the paper config has exactly 83,462,781 parameters") {
  ModelConfig c = ModelConfig::load(std::string(GXL_SOURCE_DIR) + "/configs/paper.json");
  GestureXL<float> m(c);
  CHECK(m.params().numel() >= 83462781);  // includes alignment padding between tensors
  int64_t n = 0;
  for (int i = 0; i < m.params().size(); ++i) n += m.params().entry(i).shape.numel();
  CHECK(n == 83462781);
  CHECK(m.params().entry(0).name == "r_w_bias");
  CHECK(m.params().find("decoder_layers.1.dec_attn.kv_net.weight") >= 0);
  CHECK(m.params().entry(m.params().find("encoder_layers.3.dec_attn.qkv_net.weight")).shape == Shape({3072, 1024}));
}

TEST_CASE("initialisation follows the spec and is seeded") {
  GestureXL<float> a(tiny()), b(tiny()), c(tiny());
  a.init(7);
  b.init(7);
  c.init(8);
  bool same = true, differ = false;
  for (int64_t i = 0; i < a.params().numel(); ++i) {
    same = same && a.params().values()[i] == b.params().values()[i];
    differ = differ || a.params().values()[i] != c.params().values()[i];
  }
  CHECK(same);
  CHECK(differ);
  auto& ps = a.params();
  const float* ln = ps.value(ps.find("encoder_layers.0.pos_ff.layer_norm.weight"));
  for (int k = 0; k < 8; ++k) CHECK(ln[k] == 1.f);
  int w = ps.find("encoder_layers.0.pos_ff.CoreNet.3.weight");  // in = d_inner = 12
  for (int64_t k = 0; k < ps.entry(w).shape.numel(); ++k) CHECK(std::abs(ps.value(w)[k]) <= 1 / std::sqrt(12.f));
}

TEST_CASE("every layer passes a double-precision gradient check", "[gradcheck]") {
  // Each layer alone on a small input: its parameters and its input are all checked.
  ParamStore<double> ps;
  Linear<double> lin(ps, "lin", 4, 3, true);
  LayerNorm<double> ln(ps, "ln", 4);
  Embedding<double> emb(ps, "emb", 5, 4);
  FeedForward<double> ff(ps, "ff", 4, 6, 0.25);
  RelMultiHeadAttn<double> self(ps, "self", RelMultiHeadAttn<double>::kSelf, 4, 2, 2, 0.25, 0.2);
  RelMultiHeadAttn<double> cross(ps, "cross", RelMultiHeadAttn<double>::kCross, 4, 2, 2, 0.25, 0.2);
  int u = ps.add("u", {2, 2}), v = ps.add("v", {2, 2});
  ps.allocate();
  Rng init(3);
  for (int64_t i = 0; i < ps.numel(); ++i) ps.values()[i] = init.uniform(-0.8, 0.8);
  std::vector<double> x(2 * 3 * 4), c(2 * 3 * 4), mem(2 * 2 * 4);
  for (auto* vec : {&x, &c, &mem})
    for (auto& e : *vec) e = init.uniform(-1, 1);
  Tape<double> tape;
  std::vector<double> proj(2 * 3 * 4 * 2);
  for (auto& e : proj) e = init.uniform(-1, 1);
  auto project = [&](Var<double> y) { return sum(mul(y, tape.input(y.shape(), proj.data(), false))); };
  std::vector<double> gx(x.size());
  auto loss = [&](bool bw) {
    tape.clear();
    ps.zero_grad();
    Rng rng(123);
    Context<double> ctx{tape, ps, rng, true};
    Var<double> xi = tape.input({2, 3, 4}, x.data(), true);
    Var<double> ci = tape.input({2, 3, 4}, c.data(), true);
    Var<double> mi = tape.input({2, 2, 4}, mem.data(), false);
    Var<double> l = project(lin(ctx, xi));
    l = add(l, project(ln(ctx, xi)));
    l = add(l, project(reshape(emb(ctx, {4, 0, 0, 2, 1, 3}), Shape{2, 3, 4})));
    l = add(l, project(ff(ctx, xi)));
    l = add(l, project(self(ctx, xi, xi, mi, ctx.p(u), ctx.p(v), {0, 1})));
    l = add(l, project(cross(ctx, xi, ci, mi, ctx.p(u), ctx.p(v), {1, 0})));
    if (bw) {
      tape.backward(l);
      for (size_t k = 0; k < gx.size(); ++k) gx[k] = xi.grad()[k];
    }
    return l.item();
  };
  auto targets = param_targets(ps);
  targets.push_back({"layer input", x.data(), gx.data(), int64_t(x.size())});
  auto r = gradcheck(loss, targets);
  INFO(r.summary());
  CHECK(r.ok);
}

TEST_CASE("the whole model passes a double-precision gradient check over empty, partial and full memory",
          "[gradcheck]") {
  // 2 self + 2 cross layers, Q = 3, mem_len = 6: segment 1 sees M = 0, segment 2 M = 3, segment 3 M = 6.
  // Lane 1 restarts a file before segment 3, so it holds no memory while lane 0 holds 6.
  // Memories are detached, so the loss of each segment is differentiated with its memory held fixed: the
  // memory states are recorded once and replayed for every evaluation.
  ModelConfig cfg = tiny();
  GestureXL<double> model(cfg);
  model.init(11);
  Feed<double> feed(cfg, 2, 3, 3, 21);
  std::vector<double> target(size_t(2 * 3 * cfg.pose_dim));
  Rng tr(4);
  for (auto& e : target) e = tr.uniform(-2, 2);
  std::vector<Memory<double>> states;
  {
    Tape<double> t;
    Memory<double> mem = model.make_memory(2);
    for (int s = 0; s < 3; ++s) {
      if (s == 2) mem.reset_lane(1);
      states.push_back(mem);
      Rng rng(100 + s);
      Context<double> ctx{t, model.params(), rng, true};
      model.forward(ctx, feed.seg(cfg, s, {0, 2}, {1, 0}), mem);
      t.clear();
    }
  }
  CHECK(states[1].held() == 3);
  CHECK(states[2].count == std::vector<int64_t>{6, 0});
  Tape<double> tape;
  auto loss = [&](bool bw) {
    tape.clear();
    model.params().zero_grad();
    Var<double> total;
    for (int s = 0; s < 3; ++s) {
      Memory<double> mem = states[size_t(s)];
      Rng rng(100 + s);  // fixed dropout masks
      Context<double> ctx{tape, model.params(), rng, true};
      Var<double> y = model.forward(ctx, feed.seg(cfg, s, {0, 2}, {1, 0}), mem);
      Var<double> l1 = mean(abs(sub(y, tape.input(y.shape(), target.data(), false))));
      total = s == 0 ? l1 : add(total, l1);
    }
    if (bw) tape.backward(total);
    return total.item();
  };
  auto r = gradcheck(loss, param_targets(model.params()));
  INFO(r.summary());
  CHECK(r.ok);
  // the check is not vacuous: every parameter received a gradient
  for (const auto& e : r.entries) CHECK(e.checked > 0);
}

TEST_CASE("a lane gives the same output alone or inside a batch of lanes") {
  ModelConfig cfg = tiny();
  cfg.dropout = 0;
  cfg.dropatt = 0;
  GestureXL<float> model(cfg);
  model.init(5);
  const int64_t Q = 3;
  Feed<float> solo(cfg, 1, Q, 4, 8);
  // Batch of 3 lanes: lane 1 carries the solo lane's data; lanes 0 and 2 carry other data, and lane 2
  // restarts (empty memory) at segment 2 while lane 1 keeps its memory.
  Feed<float> batch(cfg, 3, Q, 4, 9);
  auto copy_lane = [&](std::vector<float>& dst, const std::vector<float>& src, int64_t dim) {
    for (int64_t s = 0; s < 4; ++s)
      std::copy(src.begin() + s * Q * dim, src.begin() + (s + 1) * Q * dim, dst.begin() + (s * 3 + 1) * Q * dim);
  };
  copy_lane(batch.ma, solo.ma, cfg.audio_dim);
  copy_lane(batch.mt, solo.mt, cfg.text_dim);
  copy_lane(batch.ia, solo.ia, cfg.audio_dim);
  copy_lane(batch.it, solo.it, cfg.text_dim);
  Memory<float> m1 = model.make_memory(1), m3 = model.make_memory(3);
  Tape<float> t;
  Rng rng(0);
  Context<float> ctx{t, model.params(), rng, false};
  double worst = 0;
  for (int s = 0; s < 4; ++s) {
    if (s == 2) m3.reset_lane(2);
    Var<float> a = model.forward(ctx, solo.seg(cfg, s, {1}, {2}), m1);
    Var<float> b = model.forward(ctx, batch.seg(cfg, s, {0, 1, 2}, {2, 2, 0}), m3);
    for (int64_t k = 0; k < Q * cfg.pose_dim; ++k)
      worst = std::max(worst, double(std::abs(a.data()[k] - b.data()[Q * cfg.pose_dim + k])));
    t.clear();
  }
  CHECK(worst < 1e-5);
}

TEST_CASE("errors name the bad field") {
  ModelConfig cfg = tiny();
  GestureXL<float> model(cfg);
  Feed<float> f(cfg, 1, 3, 1, 1);
  Memory<float> mem = model.make_memory(1);
  Tape<float> t;
  Rng rng(0);
  Context<float> ctx{t, model.params(), rng, false};
  CHECK_THROWS_WITH(model.forward(ctx, f.seg(cfg, 0, {3}, {0}), mem), Catch::Contains("main_speaker 3"));
  Memory<float> wrong = model.make_memory(2);
  CHECK_THROWS_WITH(model.forward(ctx, f.seg(cfg, 0, {0}, {0}), wrong), Catch::Contains("lanes"));
  nlohmann::json j = cfg.to_json();
  j.erase("mem_len");
  CHECK_THROWS_WITH(ModelConfig::from_json(j), Catch::Contains("mem_len"));
  j = cfg.to_json();
  j["seg_len"] = "ninety";
  CHECK_THROWS_WITH(ModelConfig::from_json(j), Catch::Contains("seg_len"));
  j = cfg.to_json();
  j["n_layers"] = 3;
  CHECK_THROWS_WITH(ModelConfig::from_json(j), Catch::Contains("n_layers"));
}

TEST_CASE("golden: fixed seed, tiny model, output and loss match the stored values") {
  // Regenerate (only for a deliberate change of behaviour) with GXL_WRITE_GOLDEN=1.
  ModelConfig cfg = tiny();
  GestureXL<float> model(cfg);
  model.init(2023);
  Feed<float> f(cfg, 2, 3, 3, 77);
  Memory<float> mem = model.make_memory(2);
  Tape<float> t;
  std::vector<float> out;
  double loss = 0;
  for (int s = 0; s < 3; ++s) {
    Rng rng(500 + s);
    Context<float> ctx{t, model.params(), rng, true};
    Var<float> y = model.forward(ctx, f.seg(cfg, s, {0, 1}, {2, 0}), mem);
    Var<float> l = mean(abs(y));
    loss += l.item();
    out.insert(out.end(), y.data(), y.data() + y.numel());
    t.clear();
  }
  const std::string path = std::string(GXL_TESTDATA) + "/golden/tiny_model.json";
  if (std::getenv("GXL_WRITE_GOLDEN")) {
    nlohmann::json j;
    j["loss"] = loss;
    j["output"] = out;
    std::ofstream(path) << j.dump(1);
  }
  std::ifstream in(path);
  REQUIRE(in.good());
  nlohmann::json g = nlohmann::json::parse(in);
  CHECK(loss == Approx(g["loss"].get<double>()).epsilon(1e-5));
  auto ref = g["output"].get<std::vector<float>>();
  REQUIRE(ref.size() == out.size());
  for (size_t i = 0; i < out.size(); ++i) REQUIRE(out[i] == Approx(ref[i]).margin(1e-5));
}

TEST_CASE("run_inference_streaming: segment by segment, shorter last segment, causal in time") {
  ModelConfig cfg = tiny();
  GestureXL<float> model(cfg);
  model.init(3);
  const int64_t T = 10;  // seg_len 3: segments of 3, 3, 3 and 1 frames
  Feed<float> f(cfg, 1, T, 1, 13);
  StreamFeatures m{f.ma.data(), f.mt.data(), T, 1}, i{f.ia.data(), f.it.data(), T, 2};
  int64_t calls = 0;
  std::vector<float> y = run_inference_streaming(model, m, i, [&](int64_t, int64_t) { ++calls; });
  CHECK(calls == 4);
  REQUIRE(int64_t(y.size()) == T * cfg.pose_dim);
  // The first 7 frames do not depend on what follows: a 7-frame run gives the same prefix.
  StreamFeatures m7 = m, i7 = i;
  m7.frames = i7.frames = 7;
  std::vector<float> y7 = run_inference(model, m7, i7);
  for (int64_t k = 0; k < 7 * cfg.pose_dim; ++k) REQUIRE(y7[size_t(k)] == Approx(y[size_t(k)]).margin(1e-6));
  // ...and the same as forward() by hand on the first segment.
  Memory<float> mem = model.make_memory(1);
  Tape<float> t;
  Rng rng(0);
  Context<float> ctx{t, model.params(), rng, false};
  SegmentInput<float> in = f.seg(cfg, 0, {1}, {2});
  in.frames = 3;
  Var<float> first = model.forward(ctx, in, mem);
  for (int64_t k = 0; k < 3 * cfg.pose_dim; ++k) REQUIRE(first.data()[k] == Approx(y[size_t(k)]).margin(1e-6));
  i.frames = 9;
  CHECK_THROWS_WITH(run_inference(model, m, i), Catch::Contains("interlocutor has 9 frames"));
}

// The streaming inference cache (Memory::enable_inference_cache): cached memory k/v and r_net(positions)
// must give the same output as projecting [memory ; current] every segment.
#include <catch2/catch.hpp>

#include <cmath>

#include "nn/inference.h"
#include "nn/model.h"
#include "tests/nn/segment_loop.h"

using namespace gxl;

namespace {
ModelConfig small() {
  ModelConfig c;
  c.d_model = 32;
  c.n_head = 4;
  c.d_head = 8;
  c.d_inner = 64;
  c.n_self = 2;
  c.n_cross = 2;
  c.mem_len = 12;
  c.seg_len = 5;
  c.speaker_dim = 4;
  c.n_speakers = 3;
  c.audio_dim = 6;
  c.text_dim = 5;
  c.pose_dim = 7;
  return c;
}

std::vector<float> randv(int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<float> v(static_cast<size_t>(n));
  for (auto& x : v) x = float(r.normal());
  return v;
}

}  // namespace

TEST_CASE("inference with the memory k/v and position cache equals the uncached forward") {
  GestureXL<float> m(small());
  m.init(11);
  const ModelConfig& c = m.config();
  const int64_t T = 5 * 6 + 3;  // memory fills, truncates, and the last segment is short
  auto a0 = randv(T * c.audio_dim, 1), t0 = randv(T * c.text_dim, 2), a1 = randv(T * c.audio_dim, 3),
       t1 = randv(T * c.text_dim, 4);
  // the reference path: segment loop with a plain memory, no cache
  const std::vector<float> ref =
      testing::segment_loop(m, SegmentInput<float>{1, T, a0.data(), t0.data(), a1.data(), t1.data(), {1}, {2}});
  const std::vector<float> got = run_inference_streaming(m, {a0.data(), t0.data(), T, 1}, {a1.data(), t1.data(), T, 2});
  REQUIRE(got.size() == ref.size());
  double worst = 0;
  for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, double(std::abs(got[i] - ref[i])));
  CHECK(worst < 1e-5);
}

TEST_CASE("the cache is used in eval and dropped for a slot pushed without k/v") {
  GestureXL<float> m(small());
  m.init(12);
  const ModelConfig& c = m.config();
  Memory<float> mem = m.make_memory(1);
  mem.enable_inference_cache(2 * c.hd());
  const int64_t Q = c.seg_len;
  auto a = randv(Q * c.audio_dim, 5), t = randv(Q * c.text_dim, 6);
  SegmentInput<float> in{1, Q, a.data(), t.data(), a.data(), t.data(), {0}, {1}};
  Tape<float> tape;
  Rng rng(0);
  {
    NoGradGuard<float> ng(tape);
    Context<float> ctx{tape, m.params(), rng, false};
    m.forward(ctx, in, mem);
    tape.clear();
  }
  for (size_t s = 0; s < mem.slots.size(); ++s) {
    CHECK(mem.kv_ok[s]);
    CHECK(mem.kv_view(tape, int(s)).valid());
    CHECK(mem.rk_keys[s] == Q);
  }
  // The cached k/v of slot 0 (a self layer) are its rows times rows HD..3HD-1 of qkv_net.
  const int w = m.params().find("encoder_layers.0.dec_attn.qkv_net.weight");
  REQUIRE(w >= 0);
  const int64_t HD = c.hd(), d = c.d_model, L = c.mem_len;
  const float* W = m.params().value(w);
  double worst = 0;
  for (int64_t r = L - Q; r < L; ++r)
    for (int64_t o = 0; o < 2 * HD; ++o) {
      double s = 0;
      for (int64_t k = 0; k < d; ++k) s += double(mem.slots[0][size_t(r * d + k)]) * W[(HD + o) * d + k];
      worst = std::max(worst, std::abs(s - mem.kv[0][size_t(r * 2 * HD + o)]));
    }
  CHECK(worst < 1e-4);
  // A training step pushes rows without k/v: the cache of every slot is no longer trusted.
  Context<float> train{tape, m.params(), rng, true};
  m.forward(train, in, mem);
  tape.clear();
  for (size_t s = 0; s < mem.slots.size(); ++s) {
    CHECK_FALSE(mem.kv_ok[s]);
    CHECK_FALSE(mem.kv_view(tape, int(s)).valid());
  }
  mem.reset();
  CHECK(mem.kv_ok[0]);
}

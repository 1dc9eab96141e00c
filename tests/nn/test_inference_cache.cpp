// The streaming inference cache (run_inference_streaming: per layer, the k/v of the last mem_len rows and
// r_net(positions) carried across segments) must give the same output as projecting [memory ; current] every
// segment.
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

// The layer-wise schedule (forward_sequence, run_inference) against the segment-by-segment oracle
// (forward() with a plain memory): the same network output up to float rounding, for sequence lengths that are
// not a multiple of seg_len, no memory, memory not a multiple of seg_len, no cross layers, and blocks smaller
// than the sequence (k/v carried between blocks).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "nn/inference.h"
#include "nn/model.h"
#include "tests/nn/segment_loop.h"

using namespace gxl;

namespace {

ModelConfig tiny(int64_t seg, int64_t mem, int64_t n_cross) {
  ModelConfig c;
  c.d_model = 16;
  c.n_head = 2;
  c.d_head = 4;
  c.d_inner = 24;
  c.n_self = 2;
  c.n_cross = n_cross;
  c.dropout = 0.3;  // must be ignored: inference is eval mode
  c.mem_len = mem;
  c.seg_len = seg;
  c.speaker_dim = 3;
  c.n_speakers = 4;
  c.audio_dim = 5;
  c.text_dim = 4;
  c.pose_dim = 6;
  return c;
}

template <class T>
std::vector<T> randv(int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<T> v(static_cast<size_t>(n));
  for (auto& x : v) x = T(r.normal());
  return v;
}

template <class T>
struct Streams {
  std::vector<T> ma, mt, ia, it;
  int64_t T_ = 0;
  Streams(const ModelConfig& c, int64_t frames, uint64_t seed)
      : ma(randv<T>(frames * c.audio_dim, seed)),
        mt(randv<T>(frames * c.text_dim, seed + 1)),
        ia(randv<T>(frames * c.audio_dim, seed + 2)),
        it(randv<T>(frames * c.text_dim, seed + 3)),
        T_(frames) {}
  SegmentInput<T> whole() const { return {1, T_, ma.data(), mt.data(), ia.data(), it.data(), {1}, {2}}; }
};

template <class T>
double max_abs_diff(const std::vector<T>& a, const std::vector<T>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(double(a[i]) - double(b[i])));
  return worst;
}

template <class T>
double max_abs(const std::vector<T>& a) {
  double m = 0;
  for (T x : a) m = std::max(m, std::abs(double(x)));
  return m;
}

}  // namespace

TEST_CASE("layer-wise equals segment by segment (double: exact up to rounding)") {
  struct Case {
    int64_t seg, mem, n_cross, T;
  };
  // T not a multiple of seg; mem 0; mem not a multiple of seg; mem < seg; n_cross 0, 1, 2; T < seg
  const Case cases[] = {{4, 6, 2, 23}, {4, 0, 2, 10}, {4, 6, 0, 17}, {5, 12, 1, 33},
                        {4, 3, 2, 14}, {4, 8, 2, 3},  {3, 9, 2, 30}};
  for (const Case& k : cases) {
    for (int64_t block : {int64_t(1), int64_t(2), int64_t(3), int64_t(24)}) {
      INFO("seg " << k.seg << " mem " << k.mem << " n_cross " << k.n_cross << " T " << k.T << " block " << block);
      GestureXL<double> model(tiny(k.seg, k.mem, k.n_cross));
      model.init(7);
      Streams<double> s(model.config(), k.T, 100);
      const std::vector<double> ref = testing::segment_loop(model, s.whole());  // the oracle
      const std::vector<double> got = forward_sequence(model, s.whole(), block);
      REQUIRE(got.size() == size_t(k.T * model.config().pose_dim));
      REQUIRE(max_abs(ref) > 0.1);  // a non-trivial output
      CHECK(max_abs_diff(got, ref) < 1e-10);
    }
  }
}

TEST_CASE("layer-wise sees the memory: dropping it changes the output") {
  // Guards against a schedule that ignores the past: with mem_len > 0 the second segment must differ from
  // what the same frames give as a sequence of their own.
  GestureXL<double> model(tiny(4, 6, 2));
  model.init(8);
  Streams<double> s(model.config(), 8, 200);
  const std::vector<double> full = forward_sequence(model, s.whole());
  Streams<double> tail = s;
  const ModelConfig& c = model.config();
  tail.T_ = 4;
  tail.ma.erase(tail.ma.begin(), tail.ma.begin() + 4 * c.audio_dim);
  tail.mt.erase(tail.mt.begin(), tail.mt.begin() + 4 * c.text_dim);
  tail.ia.erase(tail.ia.begin(), tail.ia.begin() + 4 * c.audio_dim);
  tail.it.erase(tail.it.begin(), tail.it.begin() + 4 * c.text_dim);
  const std::vector<double> alone = forward_sequence(model, tail.whole());
  const std::vector<double> second(full.begin() + 4 * c.pose_dim, full.end());
  CHECK(max_abs_diff(second, alone) > 1e-3);
}

TEST_CASE("run_inference (layer-wise, float) equals run_inference_streaming on configs/small.json") {
  ModelConfig cfg = ModelConfig::load(std::string(GXL_SOURCE_DIR) + "/configs/small.json");
  GestureXL<float> model(cfg);
  model.init(5);
  const int64_t T = 20 * cfg.seg_len + 37;  // 20 full segments and a short one
  Streams<float> s(cfg, T, 300);
  StreamFeatures m{s.ma.data(), s.mt.data(), T, 1}, i{s.ia.data(), s.it.data(), T, 2};
  const std::vector<float> ref = run_inference_streaming(model, m, i);
  const std::vector<float> got = run_inference(model, m, i);
  const double scale = std::max(1.0, max_abs(ref));
  CHECK(max_abs_diff(got, ref) <= 1e-4 * scale);
  // blocks smaller than the sequence carry k/v between blocks
  const std::vector<float> blocks = run_inference_layerwise(model, m, i, 3);
  CHECK(max_abs_diff(blocks, ref) <= 1e-4 * scale);
}

TEST_CASE("run_inference_layerwise: float tiny configs, progress, errors") {
  GestureXL<float> model(tiny(4, 6, 2));
  model.init(9);
  Streams<float> s(model.config(), 23, 400);
  StreamFeatures m{s.ma.data(), s.mt.data(), 23, 1}, i{s.ia.data(), s.it.data(), 23, 2};
  const std::vector<float> ref = run_inference_streaming(model, m, i);
  std::vector<int64_t> done;
  const std::vector<float> got = run_inference_layerwise(model, m, i, 2, [&](int64_t d, int64_t t) {
    CHECK(t == 23);
    done.push_back(d);
  });
  CHECK(max_abs_diff(got, ref) <= 1e-5 * std::max(1.0, max_abs(ref)));
  CHECK(done == std::vector<int64_t>{8, 16, 23});  // blocks of 2 segments of 4 frames
  CHECK_THROWS_WITH(run_inference_layerwise(model, m, i, 0), Catch::Contains("block_segments"));
  StreamFeatures bad = m;
  bad.speaker = 4;
  CHECK_THROWS_WITH(run_inference(model, bad, i), Catch::Contains("main_speaker 4"));
  StreamFeatures short_i = i;
  short_i.frames = 22;
  CHECK_THROWS_WITH(run_inference(model, m, short_i), Catch::Contains("interlocutor has 22 frames"));
  SegmentInput<float> two = Streams<float>(model.config(), 4, 1).whole();
  two.lanes = 2;
  CHECK_THROWS_WITH(forward_sequence(model, two), Catch::Contains("one lane"));
}

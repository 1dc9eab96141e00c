#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "core/gradcheck.h"
#include "core/ops.h"
#include "data/bvh.h"
#include "data/forward_kinematics.h"
#include "data/motion_target.h"
#include "data/norm_stats.h"
#include "data/skeleton.h"
#include "nn/fk_loss.h"

using namespace gxl;

namespace {
const std::string kGenea1 = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/sample1.bvh";
const std::string kPymo = std::string(GXL_TESTDATA) + "/bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh";

// B lanes of Q consecutive frames from the BVH target, lane b starting at frame 37 b.
std::vector<double> lanes_of(const MotionTarget& y, int B, int Q) {
  std::vector<double> v;
  for (int b = 0; b < B; ++b)
    for (int q = 0; q < Q; ++q) v.insert(v.end(), y.row(37 * b + q), y.row(37 * b + q) + y.dim);
  return v;
}

struct Fixture {
  Bvh bvh;
  MotionTarget y;
  Skeleton s0, s1;  // lane 1: another "speaker" with longer bones
  NormStats stats;
  explicit Fixture(const std::string& path) : bvh(read_bvh(path)), y(extract_target(bvh)), s0(skeleton_from_bvh(bvh)) {
    s1 = s0;
    for (auto& t : s1.local_translation)
      for (auto& c : t) c *= 1.1;
    for (auto& t : s1.end_site_offset)
      for (auto& c : t) c *= 0.9;
    NormAccumulator acc(y.dim);
    acc.add(y.data.data(), size_t(y.frames));
    stats = acc.finish();
  }
};
}  // namespace

TEST_CASE("fk_loss: tape FK equals the plain data/ FK", "[fk_loss]") {
  Fixture fx(kGenea1);
  const int B = 2, Q = 30;
  std::vector<double> yd = lanes_of(fx.y, B, Q);
  // Non-orthonormal 6D as a network would emit it.
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0, 0.05);
  for (size_t i = 0; i < yd.size(); ++i)
    if (i % fx.y.dim >= 3) yd[i] += g(rng);
  std::vector<const Skeleton*> lanes{&fx.s0, &fx.s1};
  const int N = fx.s0.num_nodes();

  Tape<double> td;
  const auto pd = fk_positions(td.input(Shape{B, Q, fx.y.dim}, yd.data(), false), lanes);
  REQUIRE(pd.shape() == Shape({B, Q, N, 3}));
  std::vector<float> yf(yd.begin(), yd.end());
  Tape<float> tf;
  const auto pf = fk_positions(tf.input(Shape{B, Q, fx.y.dim}, yf.data(), false), lanes);
  double worst_d = 0, worst_f = 0;
  for (int b = 0; b < B; ++b)
    for (int q = 0; q < Q; ++q) {
      const auto ref = fk_target_frame(*lanes[b], yd.data() + size_t(b * Q + q) * fx.y.dim);
      for (int n = 0; n < N; ++n)
        for (int c = 0; c < 3; ++c) {
          const size_t i = ((size_t(b) * Q + q) * N + n) * 3 + c;
          worst_d = std::max(worst_d, std::fabs(pd.data()[i] - ref[n][c]));
          worst_f = std::max(worst_f, std::fabs(double(pf.data()[i]) - ref[n][c]));
        }
    }
  CHECK(worst_d < 1e-9);
  CHECK(worst_f < 1e-3);
  // Lane 1's longer bones move its joints: the lanes really use their own skeletons.
  const auto ref0 = fk_target_frame(fx.s0, yd.data() + size_t(Q) * fx.y.dim);
  CHECK(std::fabs(pd.data()[(size_t(Q) * N + 7) * 3 + 1] - ref0[7][1]) > 1.0);
}

TEST_CASE("fk_loss: fk_positions backward passes gradcheck", "[fk_loss]") {
  Fixture fx(kPymo);
  const int B = 2, Q = 3;
  std::vector<double> init = lanes_of(fx.y, B, Q);
  std::mt19937 rng(2);
  std::normal_distribution<double> g(0, 0.2);
  for (auto& v : init) v += g(rng);
  std::vector<const Skeleton*> lanes{&fx.s0, &fx.s1};
  const auto rep =
      check_op([&](std::vector<Var<double>>& x) { return fk_positions(x[0], lanes); }, {Shape{B, Q, fx.y.dim}}, {init});
  INFO(rep.summary());
  CHECK(rep.ok);
  CHECK(rep.max_err < 1e-6);
}

TEST_CASE("fk_loss: each term and the total pass gradcheck in double", "[fk_loss]") {
  Fixture fx(kPymo);
  const int B = 2, Q = 5;
  const int64_t P = fx.y.dim;
  // Standardised target from real frames; prediction = target + noise (so L1 kinks are far away).
  std::vector<double> tgt = lanes_of(fx.y, B, Q);
  std::vector<float> tf(tgt.begin(), tgt.end());
  fx.stats.standardise(tf.data(), size_t(B) * Q);
  tgt.assign(tf.begin(), tf.end());
  std::vector<double> pred = tgt, grad(pred.size());
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 0.3);
  for (auto& v : pred) v += g(rng);
  std::vector<const Skeleton*> lanes{&fx.s0, &fx.s1};

  const char* names[] = {"rot", "pos", "vel", "acc", "kin", "total"};
  for (int term = 0; term < 6; ++term) {
    INFO("term " << names[term]);
    Tape<double> tape;
    auto loss = [&](bool with_backward) {
      tape.clear();
      std::fill(grad.begin(), grad.end(), 0.0);
      const auto yp = tape.param(pred.data(), grad.data(), Shape{B, Q, P});
      const auto yt = tape.input(Shape{B, Q, P}, tgt.data(), false);
      const auto r = fk_loss(yp, yt, fx.stats, lanes);
      const Var<double> v[] = {r.rot, r.pos, r.vel, r.acc, r.kin, r.total};
      if (with_backward) tape.backward(v[term]);
      return double(v[term].item());
    };
    // The kinetic term is in cm^2 (|L| ~ 1e2), so at the default eps 1e-6 round-off (~1e-16 |L| / eps)
    // reaches 1e-6; eps 1e-5 keeps both truncation and round-off near 1e-8 (measured for every term).
    GradcheckOptions opt;
    opt.eps = 1e-5;
    const auto rep = gradcheck(loss, {{"pred", pred.data(), grad.data(), int64_t(pred.size())}}, opt);
    INFO(rep.summary());
    CHECK(rep.ok);
    CHECK(rep.max_err < 1e-7);
  }
}

TEST_CASE("fk_loss: term values match a plain computation", "[fk_loss]") {
  Fixture fx(kPymo);
  const int B = 2, Q = 6;
  const int64_t P = fx.y.dim;
  std::vector<double> tgt = lanes_of(fx.y, B, Q), pred = tgt;
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0, 0.1);
  for (auto& v : pred) v += g(rng);
  std::vector<const Skeleton*> lanes{&fx.s0, &fx.s1};
  Tape<double> tape;
  const auto r = fk_loss(tape.input(Shape{B, Q, P}, pred.data(), true), tape.input(Shape{B, Q, P}, tgt.data(), false),
                         fx.stats, lanes);

  // Plain reference: constant dims pinned (not predicted: L_r skips them, FK sees their mean), de-standardise,
  // data/ FK, explicit differences.
  const int N = fx.s0.num_nodes();
  int64_t n_pred = 0;
  for (int64_t d = 0; d < P; ++d) n_pred += !fx.stats.is_constant(int(d));
  REQUIRE(n_pred > 0);
  REQUIRE(n_pred < P);  // the fixture really has constant dims, so pinning is exercised
  double rot = 0, pos = 0, vel = 0, acc = 0, kin = 0;
  std::vector<std::vector<Vec3>> pp(size_t(B) * Q), pt(size_t(B) * Q);
  for (int f = 0; f < B * Q; ++f) {
    std::vector<double> dp(static_cast<size_t>(P)), dt(static_cast<size_t>(P));
    for (int64_t d = 0; d < P; ++d) {
      const bool c = fx.stats.is_constant(int(d));
      if (!c) rot += std::fabs(pred[f * P + d] - tgt[f * P + d]);
      dp[d] = (c ? 0.0 : pred[f * P + d]) * fx.stats.std[d] + fx.stats.mean[d];
      dt[d] = tgt[f * P + d] * fx.stats.std[d] + fx.stats.mean[d];
    }
    pp[f] = fk_target_frame(*lanes[f / Q], dp.data());
    pt[f] = fk_target_frame(*lanes[f / Q], dt.data());
  }
  for (int b = 0; b < B; ++b)
    for (int q = 0; q < Q; ++q)
      for (int n = 0; n < N; ++n) {
        const int f = b * Q + q;
        double sp = 0, st = 0;
        for (int c = 0; c < 3; ++c) {
          pos += std::fabs(pp[f][n][c] - pt[f][n][c]);
          if (q >= 1) {
            const double vp = pp[f][n][c] - pp[f - 1][n][c], vt = pt[f][n][c] - pt[f - 1][n][c];
            vel += std::fabs(vp - vt);
            sp += vp * vp;
            st += vt * vt;
          }
          if (q >= 2) {
            const double ap = pp[f][n][c] - 2 * pp[f - 1][n][c] + pp[f - 2][n][c];
            const double at = pt[f][n][c] - 2 * pt[f - 1][n][c] + pt[f - 2][n][c];
            acc += std::fabs(ap - at);
          }
        }
        if (q >= 1) kin += std::fabs(sp - st);
      }
  rot /= double(B * Q * n_pred);
  pos /= double(B * Q * N * 3);
  vel /= double(B * (Q - 1) * N * 3);
  acc /= double(B * (Q - 2) * N * 3);
  kin /= double(B * (Q - 1) * N);
  CHECK(r.rot.item() == Approx(rot).epsilon(1e-10));
  CHECK(r.pos.item() == Approx(pos).epsilon(1e-10));
  CHECK(r.vel.item() == Approx(vel).epsilon(1e-10));
  CHECK(r.acc.item() == Approx(acc).epsilon(1e-10));
  CHECK(r.kin.item() == Approx(kin).epsilon(1e-10));
  CHECK(r.total.item() == Approx(rot + 0.01 * pos + 0.5 * vel + 0.5 * acc + 0.2 * kin).epsilon(1e-10));
  CHECK(pos > 0.01);  // the noise really moves the joints

  // A constant dim gets no gradient from any term.
  Tape<double> tg;
  std::vector<double> gp(pred.size(), 0.0);
  const auto rg = fk_loss(tg.param(pred.data(), gp.data(), Shape{B, Q, P}), tg.input(Shape{B, Q, P}, tgt.data(), false),
                          fx.stats, lanes);
  tg.backward(rg.total);
  double g_const = 0, g_pred = 0;
  for (int f = 0; f < B * Q; ++f)
    for (int64_t d = 0; d < P; ++d) (fx.stats.is_constant(int(d)) ? g_const : g_pred) += std::fabs(gp[f * P + d]);
  CHECK(g_const == 0.0);
  CHECK(g_pred > 0.0);

  // Configurable weights; short segments zero the terms they cannot form.
  Tape<double> t2;
  FkLossWeights w;
  w.rot = 0;
  w.kin = 2;
  const auto r2 = fk_loss(t2.input(Shape{B, Q, P}, pred.data(), true), t2.input(Shape{B, Q, P}, tgt.data(), false),
                          fx.stats, lanes, w);
  CHECK(r2.total.item() == Approx(0.01 * pos + 0.5 * vel + 0.5 * acc + 2 * kin).epsilon(1e-10));
  Tape<double> t3;
  const auto r3 = fk_loss(t3.input(Shape{B, 1, P}, pred.data(), true), t3.input(Shape{B, 1, P}, tgt.data(), false),
                          fx.stats, lanes);
  CHECK(r3.vel.item() == 0.0);
  CHECK(r3.acc.item() == 0.0);
  CHECK(r3.kin.item() == 0.0);
  CHECK(r3.pos.item() > 0.0);
  w.pos = -1;
  CHECK_THROWS_WITH(fk_loss(t3.input(Shape{B, 1, P}, pred.data(), true), t3.input(Shape{B, 1, P}, tgt.data(), false),
                            fx.stats, lanes, w),
                    Catch::Contains("weight 'pos'"));
}

TEST_CASE("fk_loss: mismatched shapes and skeletons are errors", "[fk_loss]") {
  Fixture fx(kPymo);
  const int64_t P = fx.y.dim;
  std::vector<double> v(size_t(2 * 3 * P), 0.1);
  Tape<double> t;
  const auto y = t.input(Shape{2, 3, P}, v.data(), true);
  CHECK_THROWS_WITH(fk_positions(y, {&fx.s0}), Catch::Contains("1 lane skeletons for B = 2"));
  Skeleton other = fx.s0;
  other.parent[5] = 0;
  CHECK_THROWS_WITH(fk_positions(y, {&fx.s0, &other}), Catch::Contains("lane 1"));
  const auto bad = t.input(Shape{2, 3, P - 6}, v.data(), true);
  CHECK_THROWS_WITH(fk_positions(bad, {&fx.s0, &fx.s0}), Catch::Contains("23 joints"));
}

// The "moving" target: b_root's Yposition (the hip height) is target column 3 + 6J.
TEST_CASE("fk_loss: predicted translations (moving target) match plain FK and pass gradcheck", "[fk_loss]") {
  const Bvh bvh = read_bvh(kGenea1);
  TargetLayout tl;
  tl.moving = moving_channels(bvh);
  REQUIRE(tl.moving.size() == 1);
  const MotionTarget y = extract_target(bvh, tl);
  REQUIRE(y.dim == 502);
  Skeleton s0 = skeleton_from_bvh(bvh);
  for (const auto& ch : tl.moving) s0.moving.push_back({ch.joint, ch.axis});
  Skeleton s1 = s0;
  for (auto& t : s1.local_translation)
    for (auto& c : t) c *= 1.1;
  std::vector<const Skeleton*> lanes{&s0, &s1};
  const int B = 2, Q = 4, N = s0.num_nodes();
  std::vector<double> yd = lanes_of(y, B, Q);
  Tape<double> td;
  const auto pd = fk_positions(td.input(Shape{B, Q, y.dim}, yd.data(), false), lanes);
  double worst = 0;
  for (int b = 0; b < B; ++b)
    for (int q = 0; q < Q; ++q) {
      const auto ref = fk_target_frame(*lanes[b], yd.data() + size_t(b * Q + q) * y.dim);
      for (int n = 0; n < N; ++n)
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::fabs(pd.data()[((size_t(b) * Q + q) * N + n) * 3 + c] - ref[n][c]));
    }
  CHECK(worst < 1e-9);
  // Lane 0 reproduces the file's own joint positions, hip height included.
  for (int q = 0; q < Q; ++q) {
    const auto raw = fk_bvh_frame(bvh, 37 * 0 + q);
    for (int n = 0; n < N; ++n)
      for (int c = 0; c < 3; ++c) CHECK(std::fabs(pd.data()[(size_t(q) * N + n) * 3 + c] - raw[n][c]) < 1e-3);
  }
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.2);
  for (auto& v : yd) v += g(rng);
  // Positions near 100 cm: at eps 1e-6 round-off alone reaches ~1e-6 relative; 1e-5 keeps both errors small.
  GradcheckOptions opt;
  opt.eps = 1e-5;
  const auto rep =
      check_op([&](std::vector<Var<double>>& x) { return fk_positions(x[0], lanes); }, {Shape{B, Q, y.dim}}, {yd}, opt);
  INFO(rep.summary());
  CHECK(rep.ok);
  CHECK(rep.max_err < 1e-6);
  // The hip-height column really feeds FK: moving it moves every node below b_root.
  std::vector<double> y2(yd.begin(), yd.begin() + y.dim);
  const auto a = fk_target_frame(s0, y2.data());
  y2[size_t(y.dim - 1)] += 5.0;
  const auto c = fk_target_frame(s0, y2.data());
  CHECK(std::fabs(c[N - 1][1] - a[N - 1][1]) > 1.0);
}

TEST_CASE("fk_loss: a lane without finger capture gives zero gradient through its finger joints", "[fk_loss]") {
  Fixture fx(kGenea1);
  const int B = 2, Q = 4;
  const int64_t P = fx.y.dim;
  const int J = fx.s0.num_joints();
  const std::vector<uint8_t> fj = finger_joints(fx.s0);
  int n_fingers = 0;
  for (int j = 0; j < J; ++j) n_fingers += fj[size_t(j)];
  CHECK(n_fingers == 32);  // per hand on the GENEA skeleton: thumb0-3, index/middle/ring/pinky 1-3
  CHECK(fj[size_t(std::find(fx.s0.names.begin(), fx.s0.names.end(), "b_l_wrist") - fx.s0.names.begin())] == 0);
  std::vector<double> tgt = lanes_of(fx.y, B, Q);
  std::vector<float> tf(tgt.begin(), tgt.end());
  fx.stats.standardise(tf.data(), size_t(B) * Q);
  tgt.assign(tf.begin(), tf.end());
  std::vector<double> pred = tgt, grad(pred.size());
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 0.3);
  for (auto& v : pred) v += g(rng);
  std::vector<const Skeleton*> lanes{&fx.s0, &fx.s1};
  auto run = [&](const std::vector<uint8_t>& fingers) {
    Tape<double> tape;
    std::fill(grad.begin(), grad.end(), 0.0);
    const auto yp = tape.param(pred.data(), grad.data(), Shape{B, Q, P});
    const auto yt = tape.input(Shape{B, Q, P}, tgt.data(), false);
    const auto r = fk_loss(yp, yt, fx.stats, lanes, {}, fingers);
    tape.backward(r.total);
    return r.total.item();
  };
  const double all = run({}), both = run({1, 1});
  CHECK(all == both);  // all lanes captured: exactly the unmasked loss
  const double masked = run({1, 0});
  CHECK(masked != all);
  double finger0 = 0, finger1 = 0, body1 = 0;
  for (int q = 0; q < Q; ++q)
    for (int j = 0; j < J; ++j)
      for (int k = 0; k < 6; ++k) {
        const double g0 = std::fabs(grad[size_t((0 * Q + q) * P + 3 + 6 * j + k)]);
        const double g1 = std::fabs(grad[size_t((1 * Q + q) * P + 3 + 6 * j + k)]);
        (fj[size_t(j)] ? finger0 : body1) += fj[size_t(j)] ? g0 : g1;
        if (fj[size_t(j)]) finger1 = std::max(finger1, g1);
      }
  CHECK(finger1 == 0.0);  // exactly: the finger outputs of lane 1 do not reach the loss
  CHECK(finger0 > 0.0);   // lane 0 has fingers: they are trained
  CHECK(body1 > 0.0);     // the rest of lane 1 still is

  // The masked loss is still differentiable everywhere else: gradcheck in double.
  Tape<double> tape;
  auto loss = [&](bool with_backward) {
    tape.clear();
    std::fill(grad.begin(), grad.end(), 0.0);
    const auto yp = tape.param(pred.data(), grad.data(), Shape{B, Q, P});
    const auto yt = tape.input(Shape{B, Q, P}, tgt.data(), false);
    const auto r = fk_loss(yp, yt, fx.stats, lanes, {}, {1, 0});
    if (with_backward) tape.backward(r.total);
    return double(r.total.item());
  };
  GradcheckOptions opt;
  opt.eps = 1e-5;
  opt.max_per_target = 400;
  const auto rep = gradcheck(loss, {{"pred", pred.data(), grad.data(), int64_t(pred.size())}}, opt);
  INFO(rep.summary());
  CHECK(rep.max_err < 1e-5);
}

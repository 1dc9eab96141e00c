// metrics/: the pieces of `evaluate` against closed forms and against PyTorch's own output for the FGD encoder.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/rng.h"
#include "data/bvh.h"
#include "data/pymo_positions.h"
#include "metrics/beat_consistency.h"
#include "metrics/evaluation.h"
#include "metrics/fgd.h"
#include "metrics/frechet.h"
#include "metrics/genea_joints.h"
#include "metrics/hellinger.h"

using namespace gxl;

namespace {
const std::string kTorch = std::string(GXL_TESTDATA) + "/torch/";
const std::string kGenea = std::string(GXL_TESTDATA) + "/bvh/genea2023_skeleton/";

// The same windows as scripts/make_torch_fixture.py.
std::vector<float> formula_windows() {
  std::vector<float> x;
  for (int n = 0; n < 4; ++n)
    for (int t = 0; t < 30; ++t)
      for (int c = 0; c < 168; ++c)
        x.push_back(float(std::sin(0.37 * (n + 1) + 0.11 * t + 0.023 * c) * (1 + 0.5 * std::cos(0.05 * c))));
  return x;
}

JointPositions synthetic(int frames, int fps, const std::function<double(int t, int j, int a)>& f) {
  JointPositions x;
  x.file = "synthetic";
  x.fps = fps;
  x.frames = frames;
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < 56; ++j)
      for (int a = 0; a < 3; ++a) x.p.push_back(f(t, j, a));
  return x;
}
}  // namespace

TEST_CASE("the FGD encoder on the torch-made fixture equals PyTorch's eval-mode output") {
  FgdExtractor ex = FgdExtractor::load(kTorch + "embedding_net.pt");
  CHECK(ex.net.decoder_loaded());
  CHECK_FALSE(ex.own_norm);
  const std::vector<float> z = ex.encode(formula_windows(), 3);  // batches of 3 and 1
  std::ifstream f(kTorch + "embedding_net.json");
  const auto ref = nlohmann::json::parse(f)["features"];
  REQUIRE(z.size() == 4 * 32);
  double worst = 0, scale = 0;
  for (int n = 0; n < 4; ++n)
    for (int k = 0; k < 32; ++k) {
      worst = std::max(worst, std::abs(double(z[size_t(n * 32 + k)]) - ref[size_t(n)][size_t(k)].get<double>()));
      scale = std::max(scale, std::abs(ref[size_t(n)][size_t(k)].get<double>()));
    }
  INFO("max abs diff " << worst << ", max |feature| " << scale);
  CHECK(scale > 0.1);
  CHECK(worst < 1e-5 * scale);
}

TEST_CASE("Frechet distance: closed forms and the two trace routes agree") {
  // 1-D: (m1 - m2)^2 + (s1 - s2)^2 with sample standard deviations
  std::vector<float> a = {1, 2, 3, 4}, b = {10, 14};
  const double va = 5.0 / 3.0, vb = 8.0;
  CHECK(frechet_distance(a.data(), 4, b.data(), 2, 1) ==
        Approx(std::pow(2.5 - 12, 2) + std::pow(std::sqrt(va) - std::sqrt(vb), 2)).epsilon(1e-12));
  CHECK(frechet_distance(a.data(), 4, a.data(), 4, 1) == Approx(0).margin(1e-12));
  // d = 6 > nb = 4 (rank-deficient, the C C^T route) against S_b^(1/2) S_a S_b^(1/2) computed here
  Rng r(3);
  const int d = 6, na = 9, nb = 4;
  std::vector<float> A(size_t(na * d)), B(size_t(nb * d));
  for (auto& v : A) v = float(r.uniform(-1, 1));
  for (auto& v : B) v = float(r.uniform(-1, 1));
  auto cov = [&](const std::vector<float>& x, int n, Eigen::VectorXd& mu) {
    Eigen::MatrixXd m(n, d);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < d; ++k) m(i, k) = x[size_t(i * d + k)];
    mu = m.colwise().mean().transpose();
    m.rowwise() -= mu.transpose();
    return Eigen::MatrixXd(m.transpose() * m / double(n - 1));
  };
  Eigen::VectorXd ma, mb;
  const Eigen::MatrixXd Sa = cov(A, na, ma), Sb = cov(B, nb, mb);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Sb);
  const Eigen::MatrixXd root =
      es.eigenvectors() * es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> e2(root * Sa * root);
  const double tr = e2.eigenvalues().cwiseMax(0).cwiseSqrt().sum();
  const double want = (ma - mb).squaredNorm() + Sa.trace() + Sb.trace() - 2 * tr;
  // (S_b has rank 3: the square roots of its round-off eigenvalues, ~1e-8, bound the agreement)
  CHECK(frechet_distance(A.data(), na, B.data(), nb, d) == Approx(want).epsilon(1e-7));
  // and the D route on the same data (nb >= d) is symmetric in its arguments
  CHECK(frechet_distance(B.data(), nb, A.data(), na, d) == Approx(want).epsilon(1e-7));
}

TEST_CASE("histograms follow numpy.histogram's binning; Hellinger distance") {
  Histogram h(1, 4);
  REQUIRE(h.counts.size() == 4);
  for (double v : {0.0, 0.999, 1.0, 2.5, 4.0, 4.0001, -0.1}) h.add(v);
  CHECK(h.counts == std::vector<double>{2, 1, 1, 1});  // 4.0 closes the last bin; 4.0001 and -0.1 dropped
  Histogram w(10, 3000);
  CHECK(w.counts.size() == 300);
  w.add(2990);
  CHECK(w.counts[299] == 1);
  CHECK(hellinger_distance({1, 2, 3}, {2, 4, 6}) == Approx(0).margin(1e-7));
  CHECK(hellinger_distance({1, 0}, {0, 5}) == Approx(1));
  CHECK(hellinger_distance({1, 1}, {1, 0}) == Approx(std::sqrt(1 - std::sqrt(0.5))));
}

TEST_CASE("kinematic statistics of a constant acceleration; FGD windows keep the challenge's quirk") {
  // every joint moves with x = 0.5 a t^2 (t in s): acceleration a, jerk 0
  const double acc = 120;
  JointPositions x = synthetic(40, 30, [&](int t, int j, int a) {
    const double s = t / 30.0;
    return a == 0 ? 0.5 * acc * s * s + j : double(j * a);
  });
  const KinematicStats k = kinematic_stats(x);
  CHECK(k.acceleration == Approx(acc).epsilon(1e-9));
  CHECK(k.jerk == Approx(0).margin(1e-6));
  Histogram hs(1, 200);
  add_speeds(hs, x);
  double total = 0;
  for (double c : hs.counts) total += c;
  CHECK(total == 39 * 56);  // speeds 0.5 a (2t+1)/30^2 * 30 stay below 200 cm/s
  const FgdNorm& norm = genea2023_fgd_norm();
  std::vector<float> w;
  CHECK(fgd_windows(synthetic(60, 30, [](int, int, int) { return 0.0; }), norm, w) == 2);  // i = 0, 15; not 30
  CHECK(fgd_windows(synthetic(61, 30, [](int, int, int) { return 0.0; }), norm, w) == 3);
  CHECK(fgd_windows(synthetic(30, 30, [](int, int, int) { return 0.0; }), norm, w) == 0);
  CHECK(w.size() == size_t(5 * 30 * 168));
  CHECK(w[1] == float((0 - norm.mean[1]) / norm.std[1]));
}

TEST_CASE("PyMO's rule adds position channels to the OFFSET; a missing joint names the file") {
  const Bvh bvh = read_bvh(kGenea + "sample1.bvh");
  const JointPositions p = pymo_joint_positions(bvh, "sample1.bvh");
  const JointPositions s = bvh_joint_positions(bvh, "sample1.bvh");
  // The root is its own channels in both; the hip (b_root) sits about twice as high under PyMO's rule.
  for (int a = 0; a < 3; ++a) CHECK(p.at(0, 0)[a] == s.at(0, 0)[a]);
  double hip = 0;
  for (int t = 0; t < p.frames; ++t) hip += p.at(t, 1)[1] / p.frames;
  CHECK(hip == Approx(genea2023_fgd_norm().mean[4]).epsilon(0.05));  // the official mean: 183.04 cm
  CHECK(s.at(0, 1)[1] < 0.6 * p.at(0, 1)[1]);
  Bvh bad = bvh;
  for (auto& n : bad.nodes)
    if (n.name == "b_l_wrist") n.name = "b_l_hand";
  CHECK_THROWS_WITH(bvh_joint_positions(bad, "bad.bvh"), Catch::Contains("bad.bvh") && Catch::Contains("b_l_wrist"));
}

TEST_CASE("beat consistency: motion beats at speed minima and the Gaussian score") {
  // x oscillates with period 1 s at 28 fps over a slow drift in y: speed minima (above 10% of the mean) at the
  // turning points, t = 7 + 14 k frames
  JointPositions x = synthetic(140, 28, [](int t, int j, int a) {
    return a == 0 ? 10 * std::sin(2 * M_PI * t / 28.0) : a == 1 ? 0.2 * t : 0;
  });
  const std::vector<double> beats = motion_beats(x);
  REQUIRE(beats.size() >= 6);
  for (double b : beats) CHECK(std::abs(std::remainder(b - 0.25, 0.5)) < 1e-9);
  CHECK(beat_consistency({0.25, 0.75}, beats) == Approx(1));
  CHECK(beat_consistency({0.25 + 0.3}, {0.25}) == Approx(std::exp(-0.5)));
  CHECK(std::isnan(beat_consistency({}, beats)));
  const std::vector<double> shifted = motion_beats(x, 1.0);
  CHECK(shifted[0] == Approx(beats[0] + 1.0));
}

TEST_CASE("evaluate_sets: every key of docs/metrics.md §4; a set against itself scores 0") {
  EvaluationOptions opt;
  opt.fgd_checkpoint = kTorch + "embedding_net.pt";
  const std::vector<std::string> set = {kGenea + "sample1.bvh", kGenea + "sample2.bvh"};
  const EvaluationResult r = evaluate_sets(set, set, opt);
  for (const char* k : {"fgd", "fgd_raw", "windows_natural", "windows_generated", "files_natural", "files_generated",
                        "frames_natural", "frames_generated", "jerk_natural", "jerk_generated", "acceleration_natural",
                        "acceleration_generated", "hellinger_speed", "hellinger_acceleration"})
    CHECK(r.json.contains(k));
  CHECK(r.json.size() == 14);
  CHECK(r.json["windows_natural"] == 49 + 61);  // range(0, 759 - 30, 15) and range(0, 941 - 30, 15)
  CHECK(r.json["frames_generated"] == 759 + 941);
  CHECK(r.json["fgd"].get<double>() == Approx(0).margin(1e-6));
  CHECK(r.json["fgd_raw"].get<double>() == Approx(0).margin(1e-3));
  CHECK(r.json["hellinger_speed"].get<double>() == Approx(0).margin(1e-7));
  CHECK(r.json["jerk_natural"].get<double>() > 0);
}

TEST_CASE("both_joint_positions equals the two rules computed apart") {
  const Bvh bvh = read_bvh(kGenea + "sample2.bvh");
  JointPositions a, b;
  both_joint_positions(bvh, "sample2.bvh", a, b);
  CHECK(a.p == bvh_joint_positions(bvh, "sample2.bvh").p);
  CHECK(b.p == pymo_joint_positions(bvh, "sample2.bvh").p);
}

#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "core/error.h"
#include "data/norm_stats.h"

using namespace gxl;

TEST_CASE("norm stats: population mean and std, constant dims get std 1", "[norm]") {
  // dim 0: 1 2 3 4 (mean 2.5, pop std sqrt(1.25)); dim 1 constant 7; dim 2 constant within 1e-7.
  const std::vector<float> a{1, 7, 0.5f, 2, 7, 0.5f}, b{3, 7, 0.5f, 4, 7, 0.5f};
  NormAccumulator acc(3);
  acc.add(a.data(), 2);
  acc.add(b.data(), 2);
  CHECK(acc.count() == 4);
  const NormStats s = acc.finish();
  CHECK(s.mean[0] == Approx(2.5));
  CHECK(s.std[0] == Approx(std::sqrt(1.25)));
  CHECK(s.mean[1] == Approx(7));
  CHECK(s.std[1] == 1.0);
  CHECK(s.std[2] == 1.0);

  std::vector<float> x = a;
  s.standardise(x.data(), 2);
  CHECK(x[0] == Approx((1 - 2.5) / std::sqrt(1.25)));
  CHECK(x[1] == Approx(0).margin(1e-7));
  s.destandardise(x.data(), 2);
  for (size_t i = 0; i < x.size(); ++i) CHECK(x[i] == Approx(a[i]).margin(1e-6));
}

TEST_CASE("norm stats: merging sequences equals one pass, large offsets keep their digits", "[norm]") {
  std::mt19937 rng(3);
  std::normal_distribution<float> g(0, 1);
  const int D = 4;
  std::vector<std::vector<float>> seqs;
  for (int s = 0; s < 5; ++s) {
    std::vector<float> v(size_t(50 + 17 * s) * D);
    for (size_t i = 0; i < v.size(); ++i) v[i] = (i % D == 3 ? 1000.0f : 0.0f) + g(rng) * (1 + float(i % D));
    seqs.push_back(v);
  }
  NormAccumulator parts(D), whole(D);
  std::vector<float> all;
  for (const auto& v : seqs) {
    parts.add(v.data(), v.size() / D);
    all.insert(all.end(), v.begin(), v.end());
  }
  whole.add(all.data(), all.size() / D);
  const NormStats a = parts.finish(), b = whole.finish();
  // Reference in long double, two passes.
  for (int d = 0; d < D; ++d) {
    long double m = 0, v = 0;
    const size_t n = all.size() / D;
    for (size_t t = 0; t < n; ++t) m += all[t * D + d];
    m /= n;
    for (size_t t = 0; t < n; ++t) v += (all[t * D + d] - m) * (all[t * D + d] - m);
    const double sd = std::sqrt(double(v / n));
    CHECK(a.mean[d] == Approx(double(m)).epsilon(1e-12));
    CHECK(b.mean[d] == Approx(double(m)).epsilon(1e-12));
    CHECK(a.std[d] == Approx(sd).epsilon(1e-10));
    CHECK(b.std[d] == Approx(sd).epsilon(1e-10));
  }
}

TEST_CASE("norm stats: JSON round trip and bad JSON", "[norm]") {
  NormStats s;
  s.mean = {0.1, -2.0, 1e-9};
  s.std = {1.0, 0.3333333333333333, 2.5};
  const NormStats r = norm_stats_from_json(nlohmann::json::parse(norm_stats_to_json(s).dump()));
  CHECK(r.mean == s.mean);
  CHECK(r.std == s.std);
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0}}}), Catch::Contains("missing field 'std'"));
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0, 2.0}}, {"std", {1.0}}}),
                    Catch::Contains("'mean' has 2"));
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0}}, {"std", {0.0}}}), Catch::Contains("dim 0"));
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", "x"}, {"std", {1.0}}}),
                    Catch::Contains("'mean' must be"));
  CHECK_THROWS_AS(NormAccumulator(2).finish(), Error);
}

TEST_CASE("norm stats: constant dimensions are flagged, saved, and destandardise to their mean", "[norm]") {
  // dim 0 varies, dim 1 is exactly constant, dim 2 varies by less than 1e-6
  const std::vector<float> x = {1.f, 0.886f, 5.0f, 3.f, 0.886f, 5.0000005f, -2.f, 0.886f, 5.f};
  NormAccumulator acc(3);
  acc.add(x.data(), 3);
  const NormStats s = acc.finish();
  REQUIRE(s.constant == std::vector<uint8_t>{0, 1, 1});
  CHECK(s.predicted_mask() == std::vector<float>{1.f, 0.f, 0.f});
  // whatever the network says for a constant dim, the output is the training constant
  std::vector<float> y = {0.5f, 3.0f, -7.0f};
  s.destandardise(y.data(), 1);
  CHECK(y[0] == Approx(0.5 * s.std[0] + s.mean[0]));
  CHECK(y[1] == float(s.mean[1]));
  CHECK(y[2] == float(s.mean[2]));

  const nlohmann::json j = norm_stats_to_json(s);
  CHECK(j.at("constant") == nlohmann::json::array({1, 2}));
  const NormStats r = norm_stats_from_json(nlohmann::json::parse(j.dump()));
  CHECK(r.constant == s.constant);
  // stats written before the flag existed: nothing is constant, destandardise is the plain inverse
  const NormStats old = norm_stats_from_json(nlohmann::json{{"mean", s.mean}, {"std", s.std}});
  CHECK(old.constant.empty());
  CHECK(old.predicted_mask() == std::vector<float>{1.f, 1.f, 1.f});
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0}}, {"std", {1.0}}, {"constant", {3}}}),
                    Catch::Contains("'constant' holds dim 3"));
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0}}, {"std", {0.5}}, {"constant", {0}}}),
                    Catch::Contains("'constant' dim 0 has std 0.5"));
  CHECK_THROWS_WITH(norm_stats_from_json(nlohmann::json{{"mean", {1.0}}, {"std", {1.0}}, {"constant", "x"}}),
                    Catch::Contains("'constant' must be"));
}

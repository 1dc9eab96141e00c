// The fused kernels against their composite oracles (core/composite.h), forward and backward, in float.
#include <catch2/catch.hpp>
#include <cmath>

#include "core/composite.h"
#include "core/ops.h"

using namespace gxl;

namespace {
std::vector<float> randv(int64_t n, uint64_t seed) {
  Rng r(seed);
  std::vector<float> v(static_cast<size_t>(n));
  for (auto& x : v) x = float(r.uniform(-2, 2));
  return v;
}

// Runs f on fresh leaves, backward with a fixed seed gradient; returns output followed by input grads.
template <class F>
std::vector<float> run(F f, const std::vector<Shape>& shapes) {
  Tape<float> t;
  std::vector<Var<float>> in;
  for (size_t i = 0; i < shapes.size(); ++i) {
    auto v = randv(shapes[i].numel(), 100 + i);
    in.push_back(t.input(shapes[i], v.data(), true));
  }
  Var<float> y = f(in);
  auto seed = randv(y.numel(), 999);
  t.backward(y, seed.data());
  std::vector<float> out(y.data(), y.data() + y.numel());
  for (auto& x : in) out.insert(out.end(), x.grad(), x.grad() + x.numel());
  return out;
}

void same(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, double(std::abs(a[i] - b[i])) / (1 + std::abs(b[i])));
  CHECK(worst < 2e-5);
}
}  // namespace

TEST_CASE("fused softmax equals the composite, with and without a mask") {
  const float inf = std::numeric_limits<float>::infinity();
  auto with_mask = [&](bool fused) {
    return [=](std::vector<Var<float>>& x) {
      std::vector<float> m(6 * 9, 0.f);
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j < 9; ++j) m[size_t(i * 9 + j)] = j > i + 3 ? -inf : 0.f;
      Var<float> mask = x[0].tape->input({6, 9}, m.data(), false);
      return fused ? softmax(x[0], &mask) : composite::softmax(x[0], &mask);
    };
  };
  same(run(with_mask(true), {{2, 6, 9}}), run(with_mask(false), {{2, 6, 9}}));
  same(run([](auto& x) { return softmax(x[0]); }, {{5, 33}}),
       run([](auto& x) { return composite::softmax(x[0]); }, {{5, 33}}));
}

TEST_CASE("fused layer_norm, linear and dropout equal their composites") {
  same(run([](auto& x) { return layer_norm(x[0], x[1], x[2]); }, {{7, 64}, {64}, {64}}),
       run([](auto& x) { return composite::layer_norm(x[0], x[1], x[2]); }, {{7, 64}, {64}, {64}}));
  same(run([](auto& x) { return linear(x[0], x[1], x[2]); }, {{2, 5, 16}, {12, 16}, {12}}),
       run([](auto& x) { return composite::linear(x[0], x[1], x[2]); }, {{2, 5, 16}, {12, 16}, {12}}));
  same(run(
           [](auto& x) {
             Rng r(5);
             return dropout(x[0], 0.2, r, true);
           },
           {{40, 50}}),
       run(
           [](auto& x) {
             Rng r(5);
             return composite::dropout(x[0], 0.2, r, true);
           },
           {{40, 50}}));
}

TEST_CASE("dropout keeps about 1-p, is seeded, and is the identity in eval mode") {
  Tape<float> t;
  std::vector<float> ones(100000, 1.f);
  Var<float> x = t.input({100000}, ones.data(), true);
  Rng a(7), b(7), c(8);
  Var<float> ya = dropout(x, 0.25, a, true), yb = dropout(x, 0.25, b, true), yc = dropout(x, 0.25, c, true);
  int64_t kept = 0, same_ab = 0, same_ac = 0;
  for (int64_t i = 0; i < 100000; ++i) {
    kept += ya.data()[i] != 0;
    same_ab += ya.data()[i] == yb.data()[i];
    same_ac += ya.data()[i] == yc.data()[i];
    if (ya.data()[i] != 0) REQUIRE(ya.data()[i] == Approx(1 / 0.75));
  }
  CHECK(std::abs(kept / 100000.0 - 0.75) < 0.01);
  CHECK(same_ab == 100000);
  CHECK(same_ac < 90000);
  CHECK(a.counter == 100000);  // the stream advanced, so the next mask differs
  Rng d(7);
  Var<float> ye = dropout(x, 0.25, d, false);
  CHECK(ye.id == x.id);
}

TEST_CASE("linear_relu_dropout and linear_dropout equal their unfused forms bit for bit") {
  // Same values, gradients and stream position as linear -> relu -> dropout (and linear -> dropout).
  for (bool training : {true, false}) {
    for (bool relu_first : {true, false}) {
      INFO("training " << training << " relu " << relu_first);
      uint64_t counter[2] = {};
      auto f = [&](bool fused) {
        return [&, fused](std::vector<Var<float>>& x) {
          Rng r(11);
          r.skip(5);
          Var<float> y = relu_first ? (fused ? linear_relu_dropout(x[0], x[1], x[2], 0.25, r, training)
                                             : dropout(relu(linear(x[0], x[1], x[2])), 0.25, r, training))
                                    : (fused ? linear_dropout(x[0], x[1], x[2], 0.25, r, training)
                                             : dropout(linear(x[0], x[1], x[2]), 0.25, r, training));
          counter[fused] = r.counter;
          return y;
        };
      };
      const std::vector<Shape> shapes = {{3, 7, 16}, {24, 16}, {24}};
      const std::vector<float> a = run(f(true), shapes), b = run(f(false), shapes);
      REQUIRE(a.size() == b.size());
      int64_t differ = 0, zeros = 0;
      for (size_t i = 0; i < a.size(); ++i) {
        differ += a[i] != b[i];
        zeros += a[i] == 0;
      }
      CHECK(differ == 0);
      if (training || relu_first) CHECK(zeros > 0);  // the relu or the mask did act
      CHECK(counter[0] == counter[1]);
      CHECK(counter[1] == (training ? 5 + 3 * 7 * 24 : 5));
    }
  }
}

TEST_CASE("linear_skip_rows equals linear except for the skipped rows' input gradient") {
  const std::vector<Shape> shapes = {{3, 5, 8}, {6, 8}, {6}};
  const std::vector<float> a = run([](auto& x) { return linear_skip_rows(x[0], x[1], x[2], 2); }, shapes);
  const std::vector<float> b = run([](auto& x) { return linear(x[0], x[1], x[2]); }, shapes);
  REQUIRE(a.size() == b.size());
  const size_t ny = 3 * 5 * 6, nx = 3 * 5 * 8;
  int64_t zero_skipped = 0, differ = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool in_dx = i >= ny && i < ny + nx;
    const bool skipped = in_dx && ((i - ny) / 8) % 5 < 2;  // rows 0, 1 of each lane
    if (skipped)
      zero_skipped += a[i] == 0.f;
    else
      differ += a[i] != b[i];
  }
  CHECK(differ == 0);
  CHECK(zero_skipped == 3 * 2 * 8);
  Tape<float> t;
  std::vector<float> v(2 * 3 * 4, 1.f), w(2 * 4, 1.f);
  CHECK_THROWS_WITH(
      linear_skip_rows(t.input({2, 3, 4}, v.data(), true), t.input({2, 4}, w.data(), true), Var<float>{}, 4),
      Catch::Contains("skip"));
}

TEST_CASE("DropMask makes the same keep decisions as dropout_keep") {
  for (double p : {0.0, 1e-9, 0.1, 0.2, 0.25, 0.3, 0.5, 0.9, 0.999999}) {
    INFO("p " << p);
    Rng r(77);
    r.skip(123);
    const DropMask m(r, p);
    int64_t differ = 0;
    for (uint64_t k = 0; k < 200000; ++k) differ += m.keep(k) != dropout_keep(r, k, p);
    CHECK(differ == 0);
  }
  // at the boundary itself: a draw whose unit value equals p exactly is kept by both
  Rng r(3);
  const double p = Rng::to_unit(r.at(5));
  CHECK(DropMask(r, p).keep(5));
  CHECK(dropout_keep(r, 5, p));
  CHECK_FALSE(DropMask(r, std::nextafter(p, 1.0)).keep(5));
}

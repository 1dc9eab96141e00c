// Every core op against central differences in double. Tolerance: the harness default, 1e-6 relative
// (see core/gradcheck.h); a correct backward lands near 1e-9.
#include <catch2/catch.hpp>

#include "core/composite.h"
#include "core/gradcheck.h"
#include "core/ops.h"

using namespace gxl;
using V = Var<double>;
using Inputs = std::vector<V>;

namespace {
void expect_ok(const GradcheckReport& r) {
  INFO(r.summary());
  CHECK(r.ok);
}
// Values away from 0 so kinks (relu, abs) and poles (log, sqrt, div) are not within eps.
std::vector<double> away_from_zero(const Shape& s, uint64_t seed, double lo = 0.2, double hi = 1.5,
                                   bool signed_ = true) {
  Rng r(seed);
  std::vector<double> v(static_cast<size_t>(s.numel()));
  for (auto& x : v) x = r.uniform(lo, hi) * (signed_ && r.uniform() < 0.5 ? -1 : 1);
  return v;
}
}  // namespace

TEST_CASE("arithmetic ops with broadcasting and size-1 axes", "[gradcheck]") {
  const std::vector<std::pair<Shape, Shape>> cases = {{{3, 4}, {3, 4}}, {{3, 4}, {4}},          {{2, 3, 4}, {3, 1}},
                                                      {{1}, {2, 3}},    {{2, 1, 4}, {1, 3, 1}}, {{1, 1}, {1, 1}},
                                                      {{5}, {1}}};
  for (auto [sa, sb] : cases) {
    INFO(sa.str() << " op " << sb.str());
    expect_ok(check_op([](Inputs& x) { return add(x[0], x[1]); }, {sa, sb}));
    expect_ok(check_op([](Inputs& x) { return sub(x[0], x[1]); }, {sa, sb}));
    expect_ok(check_op([](Inputs& x) { return mul(x[0], x[1]); }, {sa, sb}));
    expect_ok(check_op([](Inputs& x) { return div(x[0], x[1]); }, {sa, sb}, {{}, away_from_zero(sb, 7)}));
  }
  expect_ok(check_op([](Inputs& x) { return add_scalar(x[0], 2.5); }, {{3, 2}}));
  expect_ok(check_op([](Inputs& x) { return mul_scalar(x[0], -1.7); }, {{3, 2}}));
  // The same input on both sides: gradients from the two uses must add.
  expect_ok(check_op([](Inputs& x) { return mul(x[0], x[0]); }, {{4, 3}}));
}

TEST_CASE("elementwise ops", "[gradcheck]") {
  for (Shape s : {Shape{7}, Shape{2, 3, 4}, Shape{1, 1}}) {
    expect_ok(check_op([](Inputs& x) { return relu(x[0]); }, {s}, {away_from_zero(s, 1)}));
    expect_ok(check_op([](Inputs& x) { return exp(x[0]); }, {s}));
    expect_ok(check_op([](Inputs& x) { return log(x[0]); }, {s}, {away_from_zero(s, 2, 0.3, 2.0, false)}));
    expect_ok(check_op([](Inputs& x) { return sqrt(x[0]); }, {s}, {away_from_zero(s, 3, 0.3, 2.0, false)}));
    expect_ok(check_op([](Inputs& x) { return abs(x[0]); }, {s}, {away_from_zero(s, 4)}));
    expect_ok(check_op([](Inputs& x) { return square(x[0]); }, {s}));
  }
}

TEST_CASE("reductions over chosen axes", "[gradcheck]") {
  const Shape s{2, 3, 4};
  expect_ok(check_op([](Inputs& x) { return sum(x[0]); }, {s}));
  expect_ok(check_op([](Inputs& x) { return sum(x[0], {1}); }, {s}));
  expect_ok(check_op([](Inputs& x) { return sum(x[0], {0, 2}, true); }, {s}));
  expect_ok(check_op([](Inputs& x) { return mean(x[0], {-1}); }, {s}));
  expect_ok(check_op([](Inputs& x) { return mean(x[0], {0, 1}, true); }, {s}));
  expect_ok(check_op([](Inputs& x) { return mean(x[0]); }, {{1}}));
}

TEST_CASE("shape ops", "[gradcheck]") {
  expect_ok(check_op([](Inputs& x) { return reshape(x[0], Shape{4, -1}); }, {{2, 3, 4}}));
  expect_ok(check_op([](Inputs& x) { return permute(x[0], {2, 0, 1}); }, {{2, 3, 4}}));
  expect_ok(check_op([](Inputs& x) { return transpose(x[0], 0, -1); }, {{2, 1, 5}}));
  expect_ok(check_op([](Inputs& x) { return narrow(x[0], 1, 1, 2); }, {{2, 4, 3}}));
  expect_ok(check_op([](Inputs& x) { return narrow(x[0], 0, 0, 1); }, {{3, 2}}));
  expect_ok(check_op(
      [](Inputs& x) {
        return concat(std::vector<V>{x[0], x[1], x[2]}, 1);
      },
      {{2, 1, 3}, {2, 4, 3}, {2, 2, 3}}));
  expect_ok(check_op([](Inputs& x) { return concat(std::vector<V>{x[0], x[1]}, 0); }, {{1, 3}, {2, 3}}));
  // Repeated indices: both lookups must add into the same table row.
  expect_ok(check_op([](Inputs& x) { return index_select(x[0], {2, 0, 2, 3}); }, {{4, 3}}));
}

TEST_CASE("matmul 2-D and batched, all transpose flags", "[gradcheck]") {
  for (bool ta : {false, true})
    for (bool tb : {false, true}) {
      INFO("ta " << ta << " tb " << tb);
      Shape a2 = ta ? Shape{4, 3} : Shape{3, 4}, b2 = tb ? Shape{5, 4} : Shape{4, 5};
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a2, b2}));
      Shape a3 = ta ? Shape{2, 4, 3} : Shape{2, 3, 4}, b3 = tb ? Shape{2, 5, 4} : Shape{2, 4, 5};
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a3, b3}));
      // 2-D right operand shared over the batch.
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a3, b2}));
    }
  expect_ok(check_op([](Inputs& x) { return matmul(x[0], x[1]); }, {{1, 1}, {1, 1}}));
}

TEST_CASE("fused kernels", "[gradcheck]") {
  expect_ok(check_op([](Inputs& x) { return linear(x[0], x[1], x[2]); }, {{2, 3, 4}, {5, 4}, {5}}));
  expect_ok(check_op([](Inputs& x) { return linear(x[0], x[1], V{}); }, {{3, 4}, {2, 4}}));
  expect_ok(check_op([](Inputs& x) { return softmax(x[0]); }, {{3, 5}}));
  expect_ok(check_op([](Inputs& x) { return softmax(x[0]); }, {{2, 1}}));
  expect_ok(check_op([](Inputs& x) { return layer_norm(x[0], x[1], x[2]); }, {{3, 6}, {6}, {6}}));
  expect_ok(check_op([](Inputs& x) { return layer_norm(x[0], x[1], x[2], 1e-3); }, {{2, 2, 4}, {4}, {4}}));
  expect_ok(check_op(
      [](Inputs& x) {
        Rng rng(42);  // same mask for every evaluation
        return dropout(x[0], 0.3, rng, true);
      },
      {{4, 5}}));
  for (bool training : {true, false}) {
    INFO("training " << training);
    expect_ok(check_op(
        [=](Inputs& x) {
          Rng rng(43);
          return linear_relu_dropout(x[0], x[1], x[2], 0.3, rng, training);
        },
        {{2, 3, 4}, {6, 4}, {6}}));
    expect_ok(check_op(
        [=](Inputs& x) {
          Rng rng(44);
          return linear_dropout(x[0], x[1], x[2], 0.3, rng, training);
        },
        {{3, 4}, {5, 4}, {5}}));
  }
}

TEST_CASE("softmax with a causal -inf mask", "[gradcheck]") {
  expect_ok(check_op(
      [](Inputs& x) {
        Tape<double>& t = *x[0].tape;
        const double inf = std::numeric_limits<double>::infinity();
        std::vector<double> m = {0, -inf, -inf, 0, 0, -inf, 0, 0, 0};
        V mask = t.input({3, 3}, m.data(), false);
        return softmax(x[0], &mask);
      },
      {{2, 3, 3}}));
}

TEST_CASE("composite oracles have the same gradients", "[gradcheck]") {
  expect_ok(check_op([](Inputs& x) { return composite::layer_norm(x[0], x[1], x[2]); }, {{3, 6}, {6}, {6}}));
  expect_ok(check_op([](Inputs& x) { return composite::softmax(x[0]); }, {{3, 5}}));
  expect_ok(check_op([](Inputs& x) { return composite::linear(x[0], x[1], x[2]); }, {{3, 4}, {2, 4}, {2}}));
}

TEST_CASE("the harness catches a wrong backward", "[gradcheck]") {
  // A deliberately wrong op: forward x^2, backward claims 3x. The check must fail.
  auto wrong = [](Inputs& x) {
    V r = x[0].tape->make("wrong_square", x[0].shape(), {x[0]}, [](Tape<double>& t, Node<double>& n) {
      double* g = t.grad_of(n.in[0]);
      const double* xv = t.node(n.in[0]).val;
      for (int64_t i = 0; i < n.shape.numel(); ++i) g[i] += 3 * xv[i] * n.grad[i];
    });
    for (int64_t i = 0; i < r.numel(); ++i) r.data()[i] = x[0].data()[i] * x[0].data()[i];
    return r;
  };
  CHECK_FALSE(check_op(wrong, {{4}}).ok);
}

// Every core op against central differences in double, and its forward against a reference written here
// in plain loops over doubles, independently of the engine. Tolerances: the harness defaults, 1e-6 relative
// for gradients (a correct backward lands near 1e-9) and 1e-12 for the forward (see core/gradcheck.h).
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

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

// ---- references: flat row-major inputs -> flat row-major output ----
using Flat = std::vector<std::vector<double>>;
std::vector<int64_t> dims(const Shape& s) { return std::vector<int64_t>(s.d, s.d + s.nd); }
int64_t count(const std::vector<int64_t>& d) {
  int64_t n = 1;
  for (int64_t v : d) n *= v;
  return n;
}
std::vector<int64_t> unravel(int64_t i, const std::vector<int64_t>& d) {
  std::vector<int64_t> c(d.size());
  for (size_t k = d.size(); k-- > 0;) {
    c[k] = i % d[k];
    i /= d[k];
  }
  return c;
}
int64_t ravel(const std::vector<int64_t>& c, const std::vector<int64_t>& d) {
  int64_t i = 0;
  for (size_t k = 0; k < d.size(); ++k) i = i * d[k] + c[k];
  return i;
}
// The element of an input of dims `in` that numpy broadcasting maps output coordinate c to.
int64_t broadcast_at(const std::vector<int64_t>& c, const std::vector<int64_t>& in) {
  const size_t lead = c.size() - in.size();
  int64_t i = 0;
  for (size_t k = 0; k < in.size(); ++k) i = i * in[k] + (in[k] == 1 ? 0 : c[lead + k]);
  return i;
}

OpReference map1(double (*f)(double)) {
  return [f](const Flat& in) {
    std::vector<double> o;
    for (double v : in[0]) o.push_back(f(v));
    return o;
  };
}
OpReference map2(const Shape& sa, const Shape& sb, double (*f)(double, double)) {
  std::vector<int64_t> a = dims(sa), b = dims(sb), out(std::max(a.size(), b.size()));
  for (size_t k = 0; k < out.size(); ++k) {
    const int64_t da = k + a.size() >= out.size() ? a[k + a.size() - out.size()] : 1;
    const int64_t db = k + b.size() >= out.size() ? b[k + b.size() - out.size()] : 1;
    out[k] = std::max(da, db);
  }
  return [=](const Flat& in) {
    std::vector<double> o(size_t(count(out)));
    for (int64_t i = 0; i < count(out); ++i) {
      const auto c = unravel(i, out);
      o[size_t(i)] = f(in[0][size_t(broadcast_at(c, a))], in[1][size_t(broadcast_at(c, b))]);
    }
    return o;
  };
}
OpReference reduce_ref(const Shape& s, std::vector<int> axes, bool is_mean) {
  const std::vector<int64_t> d = dims(s);
  std::vector<int64_t> kept = d;
  int64_t n = 1;
  for (size_t k = 0; k < d.size(); ++k) {
    const bool red = axes.empty() || std::count_if(axes.begin(), axes.end(), [&](int a) {
                                       return size_t((a + int(d.size())) % int(d.size())) == k;
                                     }) > 0;
    if (red) {
      kept[k] = 1;
      n *= d[k];
    }
  }
  return [=](const Flat& in) {
    std::vector<double> o(size_t(count(kept)), 0.0);
    for (int64_t i = 0; i < count(d); ++i) o[size_t(broadcast_at(unravel(i, d), kept))] += in[0][size_t(i)];
    if (is_mean)
      for (double& v : o) v /= double(n);
    return o;
  };
}
OpReference permute_ref(const Shape& s, std::vector<int> perm) {
  const std::vector<int64_t> d = dims(s);
  std::vector<int64_t> out(d.size());
  for (size_t k = 0; k < d.size(); ++k) out[k] = d[size_t(perm[k])];
  return [=](const Flat& in) {
    std::vector<double> o(size_t(count(out)));
    for (int64_t i = 0; i < count(out); ++i) {
      const auto c = unravel(i, out);
      std::vector<int64_t> ci(d.size());
      for (size_t k = 0; k < d.size(); ++k) ci[size_t(perm[k])] = c[k];
      o[size_t(i)] = in[0][size_t(ravel(ci, d))];
    }
    return o;
  };
}
// Concatenation along axis of inputs of the given shapes (narrow is the one-input slice case, below).
OpReference concat_ref(const std::vector<Shape>& shapes, int axis) {
  return [=](const Flat& in) {
    std::vector<int64_t> out = dims(shapes[0]);
    out[size_t(axis)] = 0;
    for (const auto& s : shapes) out[size_t(axis)] += s.d[axis];
    std::vector<double> o(size_t(count(out)));
    for (int64_t i = 0; i < count(out); ++i) {
      auto c = unravel(i, out);
      size_t k = 0;
      while (c[size_t(axis)] >= shapes[k].d[axis]) c[size_t(axis)] -= shapes[k++].d[axis];
      o[size_t(i)] = in[k][size_t(ravel(c, dims(shapes[k])))];
    }
    return o;
  };
}
OpReference narrow_ref(const Shape& s, int axis, int64_t start, int64_t len) {
  return [=](const Flat& in) {
    const std::vector<int64_t> d = dims(s);
    std::vector<int64_t> out = d;
    out[size_t(axis)] = len;
    std::vector<double> o;
    for (int64_t i = 0; i < count(out); ++i) {
      auto c = unravel(i, out);
      c[size_t(axis)] += start;
      o.push_back(in[0][size_t(ravel(c, d))]);
    }
    return o;
  };
}
// a [batch.., M, K] (stored [.., K, M] with ta), b [batch.., K, N] or 2-D (stored [.., N, K] with tb).
OpReference matmul_ref(const Shape& sa, const Shape& sb, bool ta, bool tb) {
  return [=](const Flat& in) {
    const int64_t M = ta ? sa.d[sa.nd - 1] : sa.d[sa.nd - 2], K = ta ? sa.d[sa.nd - 2] : sa.d[sa.nd - 1];
    const int64_t N = tb ? sb.d[sb.nd - 2] : sb.d[sb.nd - 1];
    const int64_t batch = sa.numel() / (M * K);
    const bool shared = sb.nd == 2;
    std::vector<double> o;
    for (int64_t bt = 0; bt < batch; ++bt)
      for (int64_t i = 0; i < M; ++i)
        for (int64_t j = 0; j < N; ++j) {
          double acc = 0;
          for (int64_t k = 0; k < K; ++k) {
            const double av = in[0][size_t(bt * M * K + (ta ? k * M + i : i * K + k))];
            const double bv = in[1][size_t((shared ? 0 : bt * K * N) + (tb ? j * K + k : k * N + j))];
            acc += av * bv;
          }
          o.push_back(acc);
        }
    return o;
  };
}
// x [R, In] (leading axes folded), W [Out, In], b [Out] (when with_bias): x W^T + b.
OpReference linear_ref(int64_t In, int64_t Out, bool with_bias) {
  return [=](const Flat& in) {
    const int64_t R = int64_t(in[0].size()) / In;
    std::vector<double> o;
    for (int64_t r = 0; r < R; ++r)
      for (int64_t k = 0; k < Out; ++k) {
        double acc = with_bias ? in[2][size_t(k)] : 0.0;
        for (int64_t i = 0; i < In; ++i) acc += in[0][size_t(r * In + i)] * in[1][size_t(k * In + i)];
        o.push_back(acc);
      }
    return o;
  };
}
// Rows of the last axis D; mask (optional, [rows % mask rows, D]) added first, -inf hides; all hidden gives 0.
std::vector<double> softmax_rows(const std::vector<double>& x, int64_t D, const std::vector<double>* mask = nullptr) {
  std::vector<double> o(x.size());
  const int64_t R = int64_t(x.size()) / D;
  for (int64_t r = 0; r < R; ++r) {
    std::vector<double> z(static_cast<size_t>(D));
    double mx = -std::numeric_limits<double>::infinity();
    for (int64_t j = 0; j < D; ++j) {
      z[size_t(j)] = x[size_t(r * D + j)];
      if (mask) z[size_t(j)] += (*mask)[size_t((r * D + j) % int64_t(mask->size()))];
      mx = std::max(mx, z[size_t(j)]);
    }
    double total = 0;
    for (int64_t j = 0; j < D; ++j) total += std::isinf(mx) ? 0.0 : std::exp(z[size_t(j)] - mx);
    for (int64_t j = 0; j < D; ++j) o[size_t(r * D + j)] = std::isinf(mx) ? 0.0 : std::exp(z[size_t(j)] - mx) / total;
  }
  return o;
}
OpReference softmax_ref(int64_t D) {
  return [=](const Flat& in) { return softmax_rows(in[0], D); };
}
OpReference layer_norm_ref(int64_t D, double eps) {
  return [=](const Flat& in) {
    std::vector<double> o;
    for (size_t r = 0; r < in[0].size() / size_t(D); ++r) {
      double m = 0, v = 0;
      for (int64_t j = 0; j < D; ++j) m += in[0][r * size_t(D) + size_t(j)] / double(D);
      for (int64_t j = 0; j < D; ++j) v += std::pow(in[0][r * size_t(D) + size_t(j)] - m, 2) / double(D);
      for (int64_t j = 0; j < D; ++j)
        o.push_back((in[0][r * size_t(D) + size_t(j)] - m) / std::sqrt(v + eps) * in[1][size_t(j)] + in[2][size_t(j)]);
    }
    return o;
  };
}
// Inverted dropout of y with the documented keep rule (dropout_keep) at stream seed's position 0.
std::vector<double> dropped(std::vector<double> y, uint64_t seed, double p) {
  const Rng rng(seed);
  for (size_t k = 0; k < y.size(); ++k) y[k] = dropout_keep(rng, k, p) ? y[k] / (1 - p) : 0.0;
  return y;
}
}  // namespace

TEST_CASE("arithmetic ops with broadcasting and size-1 axes", "[gradcheck]") {
  const std::vector<std::pair<Shape, Shape>> cases = {{{3, 4}, {3, 4}}, {{3, 4}, {4}},          {{2, 3, 4}, {3, 1}},
                                                      {{1}, {2, 3}},    {{2, 1, 4}, {1, 3, 1}}, {{1, 1}, {1, 1}},
                                                      {{5}, {1}}};
  for (auto [sa, sb] : cases) {
    INFO(sa.str() << " op " << sb.str());
    expect_ok(check_op([](Inputs& x) { return add(x[0], x[1]); }, {sa, sb},
                       map2(sa, sb, [](double a, double b) { return a + b; })));
    expect_ok(check_op([](Inputs& x) { return sub(x[0], x[1]); }, {sa, sb},
                       map2(sa, sb, [](double a, double b) { return a - b; })));
    expect_ok(check_op([](Inputs& x) { return mul(x[0], x[1]); }, {sa, sb},
                       map2(sa, sb, [](double a, double b) { return a * b; })));
    expect_ok(check_op([](Inputs& x) { return div(x[0], x[1]); }, {sa, sb},
                       map2(sa, sb, [](double a, double b) { return a / b; }), {{}, away_from_zero(sb, 7)}));
  }
  expect_ok(
      check_op([](Inputs& x) { return add_scalar(x[0], 2.5); }, {{3, 2}}, map1([](double a) { return a + 2.5; })));
  expect_ok(
      check_op([](Inputs& x) { return mul_scalar(x[0], -1.7); }, {{3, 2}}, map1([](double a) { return a * -1.7; })));
  // The same input on both sides: gradients from the two uses must add.
  expect_ok(check_op([](Inputs& x) { return mul(x[0], x[0]); }, {{4, 3}}, map1([](double a) { return a * a; })));
}

TEST_CASE("elementwise ops", "[gradcheck]") {
  for (Shape s : {Shape{7}, Shape{2, 3, 4}, Shape{1, 1}}) {
    // One line per op: the op, its shape, an independent double reference, inputs away from kinks and poles.
    expect_ok(check_op([](Inputs& x) { return relu(x[0]); }, {s}, map1([](double v) { return v > 0 ? v : 0.0; }),
                       {away_from_zero(s, 1)}));
    expect_ok(check_op([](Inputs& x) { return exp(x[0]); }, {s}, map1([](double v) { return std::exp(v); })));
    expect_ok(check_op([](Inputs& x) { return log(x[0]); }, {s}, map1([](double v) { return std::log(v); }),
                       {away_from_zero(s, 2, 0.3, 2.0, false)}));
    expect_ok(check_op([](Inputs& x) { return sqrt(x[0]); }, {s}, map1([](double v) { return std::sqrt(v); }),
                       {away_from_zero(s, 3, 0.3, 2.0, false)}));
    expect_ok(check_op([](Inputs& x) { return abs(x[0]); }, {s}, map1([](double v) { return v < 0 ? -v : v; }),
                       {away_from_zero(s, 4)}));
    expect_ok(check_op([](Inputs& x) { return square(x[0]); }, {s}, map1([](double v) { return v * v; })));
  }
}

TEST_CASE("reductions over chosen axes", "[gradcheck]") {
  const Shape s{2, 3, 4};
  expect_ok(check_op([](Inputs& x) { return sum(x[0]); }, {s}, reduce_ref(s, {}, false)));
  expect_ok(check_op([](Inputs& x) { return sum(x[0], {1}); }, {s}, reduce_ref(s, {1}, false)));
  expect_ok(check_op([](Inputs& x) { return sum(x[0], {0, 2}, true); }, {s}, reduce_ref(s, {0, 2}, false)));
  expect_ok(check_op([](Inputs& x) { return mean(x[0], {-1}); }, {s}, reduce_ref(s, {-1}, true)));
  expect_ok(check_op([](Inputs& x) { return mean(x[0], {0, 1}, true); }, {s}, reduce_ref(s, {0, 1}, true)));
  expect_ok(check_op([](Inputs& x) { return mean(x[0]); }, {{1}}, reduce_ref({1}, {}, true)));
}

TEST_CASE("shape ops", "[gradcheck]") {
  expect_ok(check_op(
      [](Inputs& x) {
        return reshape(x[0], Shape{4, -1});
      },
      {{2, 3, 4}}, [](const Flat& in) { return in[0]; }));
  expect_ok(check_op(
      [](Inputs& x) {
        return permute(x[0], {2, 0, 1});
      },
      {{2, 3, 4}}, permute_ref({2, 3, 4}, {2, 0, 1})));
  expect_ok(check_op([](Inputs& x) { return transpose(x[0], 0, -1); }, {{2, 1, 5}}, permute_ref({2, 1, 5}, {2, 1, 0})));
  expect_ok(check_op([](Inputs& x) { return narrow(x[0], 1, 1, 2); }, {{2, 4, 3}}, narrow_ref({2, 4, 3}, 1, 1, 2)));
  expect_ok(check_op([](Inputs& x) { return narrow(x[0], 0, 0, 1); }, {{3, 2}}, narrow_ref({3, 2}, 0, 0, 1)));
  expect_ok(check_op(
      [](Inputs& x) {
        return concat(std::vector<V>{x[0], x[1], x[2]}, 1);
      },
      {{2, 1, 3}, {2, 4, 3}, {2, 2, 3}}, concat_ref({{2, 1, 3}, {2, 4, 3}, {2, 2, 3}}, 1)));
  expect_ok(check_op(
      [](Inputs& x) {
        return concat(std::vector<V>{x[0], x[1]}, 0);
      },
      {{1, 3}, {2, 3}}, concat_ref({{1, 3}, {2, 3}}, 0)));
  // Repeated indices: both lookups must add into the same table row.
  expect_ok(check_op(
      [](Inputs& x) {
        return index_select(x[0], {2, 0, 2, 3});
      },
      {{4, 3}},
      [](const Flat& in) {
        std::vector<double> o;
        for (int64_t row : {2, 0, 2, 3})
          for (int64_t e = 0; e < 3; ++e) o.push_back(in[0][size_t(row * 3 + e)]);
        return o;
      }));
}

TEST_CASE("matmul 2-D and batched, all transpose flags", "[gradcheck]") {
  for (bool ta : {false, true})
    for (bool tb : {false, true}) {
      INFO("ta " << ta << " tb " << tb);
      Shape a2 = ta ? Shape{4, 3} : Shape{3, 4}, b2 = tb ? Shape{5, 4} : Shape{4, 5};
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a2, b2}, matmul_ref(a2, b2, ta, tb)));
      Shape a3 = ta ? Shape{2, 4, 3} : Shape{2, 3, 4}, b3 = tb ? Shape{2, 5, 4} : Shape{2, 4, 5};
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a3, b3}, matmul_ref(a3, b3, ta, tb)));
      // 2-D right operand shared over the batch.
      expect_ok(check_op([=](Inputs& x) { return matmul(x[0], x[1], ta, tb); }, {a3, b2}, matmul_ref(a3, b2, ta, tb)));
    }
  expect_ok(check_op([](Inputs& x) { return matmul(x[0], x[1]); }, {{1, 1}, {1, 1}},
                     matmul_ref({1, 1}, {1, 1}, false, false)));
}

TEST_CASE("fused kernels", "[gradcheck]") {
  expect_ok(
      check_op([](Inputs& x) { return linear(x[0], x[1], x[2]); }, {{2, 3, 4}, {5, 4}, {5}}, linear_ref(4, 5, true)));
  expect_ok(check_op([](Inputs& x) { return linear(x[0], x[1], V{}); }, {{3, 4}, {2, 4}}, linear_ref(4, 2, false)));
  expect_ok(check_op([](Inputs& x) { return softmax(x[0]); }, {{3, 5}}, softmax_ref(5)));
  expect_ok(check_op([](Inputs& x) { return softmax(x[0]); }, {{2, 1}}, softmax_ref(1)));
  expect_ok(
      check_op([](Inputs& x) { return layer_norm(x[0], x[1], x[2]); }, {{3, 6}, {6}, {6}}, layer_norm_ref(6, 1e-5)));
  expect_ok(check_op([](Inputs& x) { return layer_norm(x[0], x[1], x[2], 1e-3); }, {{2, 2, 4}, {4}, {4}},
                     layer_norm_ref(4, 1e-3)));
  expect_ok(check_op(
      [](Inputs& x) {
        Rng rng(42);  // same mask for every evaluation
        return dropout(x[0], 0.3, rng, true);
      },
      {{4, 5}}, [](const Flat& in) { return dropped(in[0], 42, 0.3); }));
  for (bool training : {true, false}) {
    INFO("training " << training);
    expect_ok(check_op(
        [=](Inputs& x) {
          Rng rng(43);
          return linear_relu_dropout(x[0], x[1], x[2], 0.3, rng, training);
        },
        {{2, 3, 4}, {6, 4}, {6}},
        [=](const Flat& in) {
          std::vector<double> y = linear_ref(4, 6, true)(in);
          for (double& v : y) v = v > 0 ? v : 0.0;
          return training ? dropped(y, 43, 0.3) : y;
        }));
    expect_ok(check_op(
        [=](Inputs& x) {
          Rng rng(44);
          return linear_dropout(x[0], x[1], x[2], 0.3, rng, training);
        },
        {{3, 4}, {5, 4}, {5}},
        [=](const Flat& in) {
          std::vector<double> y = linear_ref(4, 5, true)(in);
          return training ? dropped(y, 44, 0.3) : y;
        }));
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
      {{2, 3, 3}},
      [](const Flat& in) {
        const double inf = std::numeric_limits<double>::infinity();
        const std::vector<double> m = {0, -inf, -inf, 0, 0, -inf, 0, 0, 0};
        return softmax_rows(in[0], 3, &m);
      }));
}

TEST_CASE("composite oracles have the same gradients", "[gradcheck]") {
  expect_ok(check_op([](Inputs& x) { return composite::layer_norm(x[0], x[1], x[2]); }, {{3, 6}, {6}, {6}},
                     layer_norm_ref(6, 1e-5)));
  expect_ok(check_op([](Inputs& x) { return composite::softmax(x[0]); }, {{3, 5}}, softmax_ref(5)));
  expect_ok(check_op([](Inputs& x) { return composite::linear(x[0], x[1], x[2]); }, {{3, 4}, {2, 4}, {2}},
                     linear_ref(4, 2, true)));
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

namespace {
// A deliberately wrong elementwise op whose backward is consistent with its wrong forward: f = e^x + 1, so
// f' = e^x = y - 1. Central differences cannot see the offset; only the forward reference can.
struct ExpPlusOneOp {
  static constexpr const char* name = "exp_plus_one";
  template <class T>
  static T f(T x) {
    return std::exp(x) + T(1);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d (e^x + 1) = e^x = y - 1
    return g * (y - T(1));
  }
};
}  // namespace

TEST_CASE("the harness catches a wrong forward", "[gradcheck]") {
  const auto exp_ref = map1([](double v) { return std::exp(v); });
  // The wrong op passes the gradient check alone...
  const GradcheckReport alone = check_op([](Inputs& x) { return unary<ExpPlusOneOp>(x[0]); }, {{2, 3}});
  INFO(alone.summary());
  CHECK(alone.ok);
  // ...and fails once its forward is compared with exp's reference, on the forward entry only.
  const GradcheckReport r = check_op([](Inputs& x) { return unary<ExpPlusOneOp>(x[0]); }, {{2, 3}}, exp_ref);
  INFO(r.summary());
  CHECK_FALSE(r.ok);
  CHECK(r.has_forward);
  CHECK(r.max_err <= 1e-6);  // the gradients are right
  CHECK(r.forward_err > 0.1);
  REQUIRE(r.entries.size() == 2);
  CHECK(r.entries.back().forward);
  CHECK(r.summary().find("forward vs reference") != std::string::npos);
  CHECK(r.summary().find("FAIL") != std::string::npos);
  // The right op against the same reference passes; a wrong reference (log for exp) fails.
  CHECK(check_op([](Inputs& x) { return exp(x[0]); }, {{2, 3}}, exp_ref).ok);
  CHECK_FALSE(check_op([](Inputs& x) { return exp(x[0]); }, {{2, 3}}, map1([](double v) { return std::log(v); })).ok);
  // An output of the wrong size is a failure too, not an out-of-range read.
  const GradcheckReport sz = check_op([](Inputs& x) { return exp(x[0]); }, {{2, 3}},
                                      [](const Flat& in) { return std::vector<double>(5, 1.0); });
  CHECK_FALSE(sz.ok);
  CHECK(sz.summary().find("op gives 6 values, reference 5") != std::string::npos);
}

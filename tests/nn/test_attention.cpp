// The fused relative attention against finite differences and against its composite oracle, with empty,
// partial and full memory and lanes holding different amounts of memory.
#include <catch2/catch.hpp>
#include <cmath>

#include "core/gradcheck.h"
#include "nn/attention.h"
#include "nn/positional.h"

using namespace gxl;

namespace {
struct Case {
  int64_t B, Q, M, H, Dh;
  std::vector<int64_t> first;
};
std::vector<Case> cases() {
  return {{1, 4, 0, 2, 3, {0}}, {2, 3, 5, 2, 2, {0, 3}}, {3, 5, 4, 1, 4, {4, 0, 2}}, {1, 1, 2, 3, 2, {1}}};
}
}  // namespace

TEST_CASE("rel_attention gradients match finite differences", "[gradcheck]") {
  for (const auto& c : cases()) {
    const int64_t K = c.M + c.Q, HD = c.H * c.Dh;
    INFO("B " << c.B << " Q " << c.Q << " M " << c.M << " H " << c.H << " Dh " << c.Dh);
    auto op = [&](std::vector<Var<double>>& x) {
      Rng rng(1);
      return rel_attention(x[0], x[1], x[2], x[3], x[4], c.first, c.H, 0.0, rng, true);
    };
    auto r = check_op(op, {{c.B, c.Q, HD}, {c.B, K, 2 * HD}, {K, HD}, {c.H, c.Dh}, {c.H, c.Dh}});
    INFO(r.summary());
    CHECK(r.ok);
  }
}

TEST_CASE("rel_attention with attention dropout has correct gradients", "[gradcheck]") {
  const int64_t B = 2, Q = 3, M = 2, H = 2, Dh = 2, K = M + Q, HD = H * Dh;
  std::vector<int64_t> first = {0, 1};
  auto op = [&](std::vector<Var<double>>& x) {
    Rng rng(77);  // same mask every evaluation
    return rel_attention(x[0], x[1], x[2], x[3], x[4], first, H, 0.3, rng, true);
  };
  auto r = check_op(op, {{B, Q, HD}, {B, K, 2 * HD}, {K, HD}, {H, Dh}, {H, Dh}});
  INFO(r.summary());
  CHECK(r.ok);
}

TEST_CASE("fused rel_attention equals the composite oracle, forward and backward") {
  for (const auto& c : cases()) {
    const int64_t K = c.M + c.Q, HD = c.H * c.Dh;
    std::vector<Shape> shapes = {{c.B, c.Q, HD}, {c.B, K, 2 * HD}, {K, HD}, {c.H, c.Dh}, {c.H, c.Dh}};
    std::vector<std::vector<double>> grads[2];
    std::vector<double> outs[2];
    for (int fused = 0; fused < 2; ++fused) {
      Tape<double> t;
      Rng init(5);
      std::vector<Var<double>> in;
      for (auto& s : shapes) {
        std::vector<double> v(static_cast<size_t>(s.numel()));
        for (auto& x : v) x = init.uniform(-1, 1);
        in.push_back(t.input(s, v.data(), true));
      }
      Rng rng(0);
      Var<double> y = fused ? rel_attention(in[0], in[1], in[2], in[3], in[4], c.first, c.H, 0.0, rng, false)
                            : rel_attention_composite(in[0], in[1], in[2], in[3], in[4], c.first, c.H);
      std::vector<double> seed(static_cast<size_t>(y.numel()));
      Rng sr(9);
      for (auto& x : seed) x = sr.uniform(-1, 1);
      t.backward(y, seed.data());
      outs[fused].assign(y.data(), y.data() + y.numel());
      for (auto& x : in) grads[fused].emplace_back(x.grad(), x.grad() + x.numel());
    }
    for (size_t i = 0; i < outs[0].size(); ++i) REQUIRE(outs[1][i] == Approx(outs[0][i]).margin(1e-12));
    for (size_t k = 0; k < grads[0].size(); ++k)
      for (size_t i = 0; i < grads[0][k].size(); ++i) REQUIRE(grads[1][k][i] == Approx(grads[0][k][i]).margin(1e-12));
  }
}

TEST_CASE("a lane's attention does not depend on the other lanes' memory") {
  // Lane 0 alone with 2 memory rows, versus lane 0 inside a batch whose other lane holds 5.
  const int64_t Q = 3, H = 2, Dh = 3, HD = 6;
  Rng r(11);
  auto rnd = [&](int64_t n) {
    std::vector<double> v(static_cast<size_t>(n));
    for (auto& x : v) x = r.uniform(-1, 1);
    return v;
  };
  auto q = rnd(Q * HD), kv_own = rnd((2 + Q) * 2 * HD), u = rnd(H * Dh), vb = rnd(H * Dh);
  auto pos_rk = [&](Tape<double>& t, int64_t K) {  // rk must be a function of distance only
    Var<double> P = relative_positions(t, K, HD);
    return P;
  };
  Tape<double> t1;
  Rng g(0);
  Var<double> alone = rel_attention(
      t1.input({1, Q, HD}, q.data(), false), t1.input({1, 2 + Q, 2 * HD}, kv_own.data(), false), pos_rk(t1, 2 + Q),
      t1.input({H, Dh}, u.data(), false), t1.input({H, Dh}, vb.data(), false), {0}, H, 0.0, g, false);
  // batch: lane 0 = same data right-aligned in a 5-row memory, lane 1 = other data
  const int64_t M = 5, K = M + Q;
  std::vector<double> qb(size_t(2 * Q * HD)), kvb(size_t(2 * K * 2 * HD), 0.0);
  std::copy(q.begin(), q.end(), qb.begin());
  auto other = rnd(Q * HD);
  std::copy(other.begin(), other.end(), qb.begin() + Q * HD);
  std::copy(kv_own.begin(), kv_own.end(), kvb.begin() + (M - 2) * 2 * HD);
  auto kv1 = rnd(K * 2 * HD);
  std::copy(kv1.begin(), kv1.end(), kvb.begin() + K * 2 * HD);
  Tape<double> t2;
  Var<double> batch = rel_attention(t2.input({2, Q, HD}, qb.data(), false), t2.input({2, K, 2 * HD}, kvb.data(), false),
                                    pos_rk(t2, K), t2.input({H, Dh}, u.data(), false),
                                    t2.input({H, Dh}, vb.data(), false), {M - 2, 0}, H, 0.0, g, false);
  for (int64_t i = 0; i < Q * HD; ++i) CHECK(batch.data()[i] == Approx(alone.data()[i]).margin(1e-12));
}

TEST_CASE("rel_attention backward overwrites fresh gradients and adds to pre-filled ones") {
  // Fresh buffers take the first-writer path (beta 0 / assign); pre-filled ones must become 5 + the fresh result.
  for (const auto& c : cases()) {
    const int64_t K = c.M + c.Q, HD = c.H * c.Dh;
    std::vector<Shape> shapes = {{c.B, c.Q, HD}, {c.B, K, 2 * HD}, {K, HD}, {c.H, c.Dh}, {c.H, c.Dh}};
    std::vector<std::vector<float>> grads[2];
    for (int prefill = 0; prefill < 2; ++prefill) {
      Tape<float> t;
      Rng init(5);
      std::vector<Var<float>> in;
      for (auto& s : shapes) {
        std::vector<float> v(static_cast<size_t>(s.numel()));
        for (auto& x : v) x = float(init.uniform(-1, 1));
        in.push_back(t.input(s, v.data(), true));
        if (prefill) {
          float* g = t.grad_of(in.back());
          for (int64_t i = 0; i < s.numel(); ++i) g[i] = 5.0f;
        }
      }
      Rng rng(3);
      Var<float> y = rel_attention(in[0], in[1], in[2], in[3], in[4], c.first, c.H, 0.2, rng, true);
      std::vector<float> seed(static_cast<size_t>(y.numel()));
      Rng sr(9);
      for (auto& x : seed) x = float(sr.uniform(-1, 1));
      t.backward(y, seed.data());
      for (auto& x : in) grads[prefill].emplace_back(x.grad(), x.grad() + x.numel());
    }
    for (size_t k = 0; k < grads[0].size(); ++k)
      for (size_t i = 0; i < grads[0][k].size(); ++i) {
        INFO("input " << k << " element " << i);
        REQUIRE(grads[1][k][i] == Approx(5.0f + grads[0][k][i]).margin(1e-5));
      }
  }
}

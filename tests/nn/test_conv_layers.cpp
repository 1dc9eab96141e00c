// Conv1d, ConvTranspose1d, BatchNorm1d (train and eval) and LeakyReLU: forward against direct loops, and a
// double-precision gradient check of every parameter and the input (harness tolerance, 1e-6 relative).
#include <catch2/catch.hpp>
#include <cmath>

#include "core/gradcheck.h"
#include "core/ops.h"
#include "nn/batch_norm1d.h"
#include "nn/conv1d.h"
#include "nn/conv_transpose1d.h"
#include "nn/leaky_relu.h"

using namespace gxl;

namespace {
struct Bench {
  ParamStore<double> ps;
  Tape<double> tape;
  Rng init{5};
  std::vector<double> x, gx, proj;
  Shape xs;

  void fill(const Shape& s) {
    xs = s;
    x.resize(size_t(s.numel()));
    gx.assign(x.size(), 0);
    for (auto& e : x) e = init.uniform(-1, 1);
    for (int64_t i = 0; i < ps.numel(); ++i) ps.values()[i] = init.uniform(-0.8, 0.8);
  }
  // Checks d/d(params, x) of sum(layer(x) * r) with a fixed random r; buffers (no gradient) are left out.
  template <class F>
  GradcheckReport check(F layer, bool training) {
    auto loss = [&](bool bw) {
      tape.clear();
      ps.zero_grad();
      Rng rng(1);
      Context<double> ctx{tape, ps, rng, training};
      Var<double> xi = tape.input(xs, x.data(), true);
      Var<double> y = layer(ctx, xi);
      if (proj.size() != size_t(y.numel())) {
        Rng pr(9);
        proj.resize(size_t(y.numel()));
        for (auto& e : proj) e = pr.uniform(-1, 1);
      }
      Var<double> l = sum(mul(y, tape.input(y.shape(), proj.data(), false)));
      if (bw) {
        tape.backward(l);
        for (size_t k = 0; k < gx.size(); ++k) gx[k] = xi.grad()[k];
      }
      return l.item();
    };
    std::vector<GradcheckTarget> targets;
    for (auto& t : param_targets(ps))
      if (t.name.find("running_") == std::string::npos && t.name.find("num_batches") == std::string::npos)
        targets.push_back(t);
    targets.push_back({"input", x.data(), gx.data(), int64_t(x.size())});
    return gradcheck(loss, targets);
  }
};
}  // namespace

TEST_CASE("conv1d equals the direct sum and passes the gradient check", "[gradcheck]") {
  for (int stride : {1, 2}) {
    for (bool bias : {true, false}) {
      INFO("stride " << stride << " bias " << bias);
      Bench b;
      Conv1d<double> conv(b.ps, "conv", 3, 4, stride == 2 ? 4 : 3, stride, bias);
      b.ps.allocate();
      b.fill({2, 3, 9});
      Rng rng(0);
      Context<double> ctx{b.tape, b.ps, rng, false};
      Var<double> y = conv(ctx, b.tape.input(b.xs, b.x.data(), false));
      const int64_t K = conv.kernel, Lout = (9 - K) / stride + 1;
      REQUIRE(y.shape() == Shape{2, 4, Lout});
      double worst = 0;
      for (int n = 0; n < 2; ++n)
        for (int o = 0; o < 4; ++o)
          for (int l = 0; l < Lout; ++l) {
            double s = bias ? b.ps.value(conv.bias)[o] : 0;
            for (int c = 0; c < 3; ++c)
              for (int k = 0; k < K; ++k)
                s += b.ps.value(conv.weight)[(o * 3 + c) * K + k] * b.x[size_t((n * 3 + c) * 9 + l * stride + k)];
            worst = std::max(worst, std::abs(s - y.data()[(n * 4 + o) * Lout + l]));
          }
      CHECK(worst < 1e-12);
      auto r = b.check(conv, true);
      INFO(r.summary());
      CHECK(r.ok);
    }
  }
}

TEST_CASE("conv_transpose1d equals the direct scatter and passes the gradient check", "[gradcheck]") {
  for (int stride : {1, 2}) {
    INFO("stride " << stride);
    Bench b;
    ConvTranspose1d<double> ct(b.ps, "ct", 3, 2, 3, stride, true);
    b.ps.allocate();
    b.fill({2, 3, 5});
    Rng rng(0);
    Context<double> ctx{b.tape, b.ps, rng, false};
    Var<double> y = ct(ctx, b.tape.input(b.xs, b.x.data(), false));
    const int64_t Lout = (5 - 1) * stride + 3;
    REQUIRE(y.shape() == Shape{2, 2, Lout});
    std::vector<double> ref(size_t(2 * 2 * Lout));
    for (int n = 0; n < 2; ++n)
      for (int o = 0; o < 2; ++o) {
        for (int i = 0; i < Lout; ++i) ref[size_t((n * 2 + o) * Lout + i)] = b.ps.value(ct.bias)[o];
        for (int c = 0; c < 3; ++c)
          for (int l = 0; l < 5; ++l)
            for (int k = 0; k < 3; ++k)
              ref[size_t((n * 2 + o) * Lout + l * stride + k)] +=
                  b.x[size_t((n * 3 + c) * 5 + l)] * b.ps.value(ct.weight)[(c * 2 + o) * 3 + k];
      }
    double worst = 0;
    for (size_t i = 0; i < ref.size(); ++i) worst = std::max(worst, std::abs(ref[i] - y.data()[i]));
    CHECK(worst < 1e-12);
    auto r = b.check(ct, true);
    INFO(r.summary());
    CHECK(r.ok);
  }
}

TEST_CASE("batch_norm1d in training and eval mode passes the gradient check", "[gradcheck]") {
  for (Shape s : {Shape{5, 3}, Shape{3, 4, 6}}) {
    for (bool training : {true, false}) {
      INFO(s.str() << (training ? " train" : " eval"));
      Bench b;
      BatchNorm1d<double> bn(b.ps, "bn", s[1]);
      b.ps.allocate();
      b.fill(s);
      for (int64_t c = 0; c < s[1]; ++c) b.ps.value(bn.running_var)[c] = 0.5 + 0.3 * double(c);
      auto r = b.check(bn, training);
      INFO(r.summary());
      CHECK(r.ok);
    }
  }
}

TEST_CASE("batch_norm1d normalises with batch statistics and updates the running ones as PyTorch does") {
  Bench b;
  BatchNorm1d<double> bn(b.ps, "bn", 2);
  b.ps.allocate();
  bn.reset(b.ps);
  // channel 0: 1, 2, 3, 4 (mean 2.5, biased var 1.25, unbiased 5/3); channel 1: constant 7
  std::vector<double> x = {1, 7, 2, 7, 3, 7, 4, 7};
  Rng rng(0);
  Context<double> train{b.tape, b.ps, rng, true};
  Var<double> y = bn(train, b.tape.input({4, 2}, x.data(), false));
  CHECK(y.data()[0] == Approx(-1.5 / std::sqrt(1.25 + 1e-5)).epsilon(1e-12));
  CHECK(y.data()[1] == 0.0);
  CHECK(b.ps.value(bn.running_mean)[0] == Approx(0.25).epsilon(1e-12));
  CHECK(b.ps.value(bn.running_mean)[1] == Approx(0.7).epsilon(1e-12));
  CHECK(b.ps.value(bn.running_var)[0] == Approx(0.9 + 0.1 * 5.0 / 3.0).epsilon(1e-12));
  CHECK(b.ps.value(bn.running_var)[1] == Approx(0.9).epsilon(1e-12));
  CHECK(b.ps.value(bn.num_batches_tracked)[0] == 1.0);
  Context<double> eval{b.tape, b.ps, rng, false};
  Var<double> e = bn(eval, b.tape.input({4, 2}, x.data(), false));
  CHECK(e.data()[0] == Approx((1 - 0.25) / std::sqrt(0.9 + 0.5 / 3.0 + 1e-5)).epsilon(1e-12));
}

TEST_CASE("leaky_relu with slopes 0.2 and 1 passes the gradient check", "[gradcheck]") {
  for (double slope : {0.2, 1.0}) {
    Bench b;
    b.ps.allocate();
    b.fill({3, 4});
    for (auto& v : b.x) v = v < 0 ? v - 0.1 : v + 0.1;  // no kink within eps
    LeakyReLU<double> act{slope};
    Rng rng(0);
    Context<double> ctx{b.tape, b.ps, rng, false};
    Var<double> y = act(ctx, b.tape.input(b.xs, b.x.data(), false));
    for (size_t i = 0; i < b.x.size(); ++i) CHECK(y.data()[i] == (b.x[i] > 0 ? b.x[i] : slope * b.x[i]));
    auto r = b.check(act, false);
    INFO(r.summary());
    CHECK(r.ok);
  }
}

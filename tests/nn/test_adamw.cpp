#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/param_store.h"
#include "core/safetensors.h"
#include "core/tape.h"
#include "nn/adamw.h"

using namespace gxl;
using Catch::Matchers::Contains;

namespace {

// Puts g into parameter i's gradient the way training does: through the tape, which marks it touched.
template <class T>
void give_grad(ParamStore<T>& s, int i, const std::vector<T>& g) {
  Tape<T> tape;
  Var<T> v = s.var(tape, i);
  tape.backward(v, g.data());
}

// The two-parameter store of the hand-computed test: w [2] = {1, -0.5}, b [1] = {2}.
template <class T>
void make_store(ParamStore<T>& s) {
  s.add("w", Shape{2});
  s.add("b", Shape{1});
  s.allocate();
  s.value(0)[0] = T(1.0);
  s.value(0)[1] = T(-0.5);
  s.value(1)[0] = T(2.0);
}

// Gradients of the three steps; b gets none on step 2.
const std::vector<double> kGw[3] = {{0.5, -1.0}, {0.1, 0.3}, {-0.2, 0.4}};
const std::vector<double> kGb[3] = {{0.2}, {}, {1.0}};

template <class T>
void run_step(ParamStore<T>& s, AdamW<T>& opt, int step) {
  s.zero_grad();
  give_grad(s, 0, std::vector<T>(kGw[step].begin(), kGw[step].end()));
  if (!kGb[step].empty()) give_grad(s, 1, std::vector<T>(kGb[step].begin(), kGb[step].end()));
  opt.step();
}

// One AdamW update of one element in T, the scalar formula of docs/specs.md §7, written independently
// of nn/adamw.cpp's loop.
template <class T>
void scalar_update(T& p, T& m, T& v, T g, int64_t t, const AdamWOptions& o) {
  p = p * T(1.0 - o.lr * o.weight_decay);
  m = T(o.beta1) * m + T(1.0 - o.beta1) * g;
  v = T(o.beta2) * v + T(1.0 - o.beta2) * g * g;
  const double bc1 = 1.0 - std::pow(o.beta1, double(t)), bc2 = 1.0 - std::pow(o.beta2, double(t));
  const T denom = std::sqrt(v) / T(std::sqrt(bc2)) + T(o.eps);
  p = p - T(o.lr / bc1) * m / denom;
}

}  // namespace

TEST_CASE("AdamW: defaults are torch.optim.AdamW's", "[adamw]") {
  AdamWOptions o;
  CHECK(o.lr == 1e-3);
  CHECK(o.beta1 == 0.9);
  CHECK(o.beta2 == 0.999);
  CHECK(o.eps == 1e-8);
  CHECK(o.weight_decay == 1e-2);
}

TEST_CASE("AdamW<double>: three hand-computed steps, b skipped on step 2", "[adamw]") {
  ParamStore<double> s;
  make_store(s);
  AdamWOptions o;
  o.lr = 0.1;
  o.weight_decay = 0.1;  // decay factor 1 - lr*wd = 0.99
  AdamW<double> opt(s, o);
  const double eps = 1e-8;

  // Step 1 (t = 1): bc1 = 0.1, bc2 = 0.001. For every element m = 0.1 g, v = 0.001 g^2, so
  // sqrt(v)/sqrt(bc2) = |g| and the update is lr * (0.1 g / 0.1) / (|g| + eps) ~ lr * sign(g).
  run_step(s, opt, 0);
  // w0: 1 * 0.99 - 0.1 * 0.05 / 0.1 / (0.5 + eps)
  CHECK(s.value(0)[0] == Approx(0.99 - 1.0 * 0.05 / (0.5 + eps)).epsilon(1e-15));
  CHECK(s.value(0)[0] == Approx(0.890000002).epsilon(1e-12));
  // w1: -0.5 * 0.99 - 1.0 * (-0.1) / (1.0 + eps)
  CHECK(s.value(0)[1] == Approx(-0.495 + 0.1 / (1.0 + eps)).epsilon(1e-15));
  CHECK(s.value(0)[1] == Approx(-0.395000001).epsilon(1e-12));
  // b: 2 * 0.99 - 1.0 * 0.02 / (0.2 + eps)
  CHECK(s.value(1)[0] == Approx(1.98 - 0.02 / (0.2 + eps)).epsilon(1e-15));
  CHECK(opt.exp_avg(0)[0] == Approx(0.05).epsilon(1e-15));
  CHECK(opt.exp_avg_sq(0)[1] == Approx(0.001).epsilon(1e-15));
  CHECK(opt.step_count(0) == 1);
  CHECK(opt.step_count(1) == 1);
  const double b_after1 = s.value(1)[0], mb1 = opt.exp_avg(1)[0], vb1 = opt.exp_avg_sq(1)[0];
  const double w0_1 = s.value(0)[0], w1_1 = s.value(0)[1];

  // Step 2 (t = 2 for w only): bc1 = 1 - 0.81 = 0.19, bc2 = 1 - 0.998001 = 0.001999.
  run_step(s, opt, 1);
  const double m_w0_2 = 0.9 * 0.05 + 0.1 * 0.1, v_w0_2 = 0.999 * 0.00025 + 0.001 * 0.01;
  const double m_w1_2 = 0.9 * -0.1 + 0.1 * 0.3, v_w1_2 = 0.999 * 0.001 + 0.001 * 0.09;
  const double w0_2 = w0_1 * 0.99 - (0.1 / 0.19) * m_w0_2 / (std::sqrt(v_w0_2) / std::sqrt(0.001999) + eps);
  const double w1_2 = w1_1 * 0.99 - (0.1 / 0.19) * m_w1_2 / (std::sqrt(v_w1_2) / std::sqrt(0.001999) + eps);
  CHECK(s.value(0)[0] == Approx(w0_2).epsilon(1e-13));
  CHECK(s.value(0)[1] == Approx(w1_2).epsilon(1e-13));
  CHECK(s.value(0)[0] == Approx(0.8007959063646517).epsilon(1e-12));
  CHECK(s.value(0)[1] == Approx(-0.34826514241922635).epsilon(1e-12));
  // b had no gradient: bit-for-bit unchanged, no decay, step count stays 1.
  CHECK(s.value(1)[0] == b_after1);
  CHECK(opt.exp_avg(1)[0] == mb1);
  CHECK(opt.exp_avg_sq(1)[0] == vb1);
  CHECK(opt.step_count(0) == 2);
  CHECK(opt.step_count(1) == 1);

  // Step 3: w at t = 3 (bc1 = 0.271, bc2 = 1 - 0.999^3 = 0.002997001), b at t = 2 (bc1 0.19, bc2 0.001999).
  run_step(s, opt, 2);
  const double m_w0_3 = 0.9 * m_w0_2 + 0.1 * -0.2, v_w0_3 = 0.999 * v_w0_2 + 0.001 * 0.04;
  const double m_w1_3 = 0.9 * m_w1_2 + 0.1 * 0.4, v_w1_3 = 0.999 * v_w1_2 + 0.001 * 0.16;
  const double w0_3 = w0_2 * 0.99 - (0.1 / 0.271) * m_w0_3 / (std::sqrt(v_w0_3) / std::sqrt(0.002997001) + eps);
  const double w1_3 = w1_2 * 0.99 - (0.1 / 0.271) * m_w1_3 / (std::sqrt(v_w1_3) / std::sqrt(0.002997001) + eps);
  const double m_b = 0.9 * 0.02 + 0.1 * 1.0, v_b = 0.999 * 0.00004 + 0.001 * 1.0;
  const double b_3 = b_after1 * 0.99 - (0.1 / 0.19) * m_b / (std::sqrt(v_b) / std::sqrt(0.001999) + eps);
  CHECK(s.value(0)[0] == Approx(w0_3).epsilon(1e-13));
  CHECK(s.value(0)[1] == Approx(w1_3).epsilon(1e-13));
  CHECK(s.value(1)[0] == Approx(b_3).epsilon(1e-13));
  CHECK(s.value(0)[0] == Approx(0.7583525727518424).epsilon(1e-12));
  CHECK(s.value(0)[1] == Approx(-0.3367765870423919).epsilon(1e-12));
  CHECK(s.value(1)[0] == Approx(1.7750953799370053).epsilon(1e-12));
  CHECK(opt.exp_avg(1)[0] == Approx(m_b).epsilon(1e-15));
  CHECK(opt.exp_avg_sq(1)[0] == Approx(v_b).epsilon(1e-15));
  CHECK(opt.step_count(0) == 3);
  CHECK(opt.step_count(1) == 2);
}

TEST_CASE("AdamW<float>: matches the scalar formula in float, incl. the parallel path", "[adamw]") {
  // w as in the hand test, plus a tensor large enough for the OpenMP branch.
  const int64_t big = 3 * 16384 + 5;
  ParamStore<float> s;
  s.add("w", Shape{2});
  s.add("b", Shape{1});
  s.add("big", Shape{big});
  s.allocate();
  s.value(0)[0] = 1.0f;
  s.value(0)[1] = -0.5f;
  s.value(1)[0] = 2.0f;
  for (int64_t k = 0; k < big; ++k) s.value(2)[k] = std::sin(0.001f * float(k));
  AdamWOptions o;
  o.lr = 1e-2;
  AdamW<float> opt(s, o);

  std::vector<float> p(size_t(s.numel())), m(p.size(), 0.0f), v(p.size(), 0.0f);
  std::copy(s.values(), s.values() + s.numel(), p.begin());
  int64_t t[3] = {0, 0, 0};
  for (int step = 0; step < 3; ++step) {
    s.zero_grad();
    std::vector<float> gbig(static_cast<size_t>(big));
    for (int64_t k = 0; k < big; ++k) gbig[size_t(k)] = std::cos(0.37f * float(k) + float(step));
    std::vector<std::vector<float>> g = {std::vector<float>(kGw[step].begin(), kGw[step].end()),
                                         std::vector<float>(kGb[step].begin(), kGb[step].end()), gbig};
    for (int i = 0; i < 3; ++i) {
      if (g[size_t(i)].empty()) continue;
      give_grad(s, i, g[size_t(i)]);
      ++t[i];
      const int64_t off = s.entry(i).offset;
      for (size_t k = 0; k < g[size_t(i)].size(); ++k)
        scalar_update(p[size_t(off) + k], m[size_t(off) + k], v[size_t(off) + k], g[size_t(i)][k], t[i], o);
    }
    opt.step();
  }
  // Equal up to float rounding (FMA contraction may differ between the two loops).
  int bad = 0;
  for (int i = 0; i < 3; ++i) {
    const int64_t off = s.entry(i).offset;
    for (int64_t k = 0; k < s.entry(i).shape.numel(); ++k) {
      const size_t j = size_t(off + k);
      if (std::abs(s.values()[j] - p[j]) > 4e-7f * std::max(1.0f, std::abs(p[j])) ||
          std::abs(opt.exp_avg(i)[k] - m[j]) > 1e-6f * std::abs(m[j]) + 1e-12f ||
          std::abs(opt.exp_avg_sq(i)[k] - v[j]) > 1e-6f * std::abs(v[j]) + 1e-15f)
        ++bad;
    }
  }
  CHECK(bad == 0);
  CHECK(opt.step_count(0) == 3);
  CHECK(opt.step_count(1) == 2);
  CHECK(opt.step_count(2) == 3);
}

TEST_CASE("AdamW<float>: matches a torch.optim.AdamW 1.13 run (fixture)", "[adamw]") {
  SafetensorsFile f = SafetensorsFile::open(std::string(GXL_TESTDATA) + "/safetensors/adamw_torch.safetensors");
  const nlohmann::json hp = nlohmann::json::parse(f.metadata().at("adamw"));
  AdamWOptions o;
  o.lr = hp["lr"];
  o.beta1 = hp["betas"][0];
  o.beta2 = hp["betas"][1];
  o.eps = hp["eps"];
  o.weight_decay = hp["weight_decay"];
  ParamStore<float> s;
  const std::vector<std::string> names = {"a", "b"};
  for (const auto& n : names) s.add(n, Shape(f.entry("init." + n).shape));
  s.allocate();
  for (int i = 0; i < 2; ++i) f.read_f32("init." + names[size_t(i)], s.value(i));
  AdamW<float> opt(s, o);
  int skipped = 0;
  for (int step = 1; step <= 4; ++step) {
    s.zero_grad();
    for (int i = 0; i < 2; ++i) {
      const std::string key = "grad." + std::to_string(step) + "." + names[size_t(i)];
      if (!f.contains(key)) {
        ++skipped;
        continue;
      }
      give_grad(s, i, f.read_f32(key));
    }
    opt.step();
  }
  CHECK(skipped == 1);
  double max_dm = 0, max_dp = 0;
  for (int i = 0; i < 2; ++i) {
    const std::string& n = names[size_t(i)];
    CHECK(opt.step_count(i) == hp["steps"][n].get<int64_t>());
    const std::vector<float> want = f.read_f32("final." + n), wm = f.read_f32("exp_avg." + n),
                             wv = f.read_f32("exp_avg_sq." + n);
    for (size_t k = 0; k < want.size(); ++k) {
      CHECK(s.value(i)[k] == Approx(want[k]).epsilon(1e-6).margin(1e-7));
      // m is a sum of +-g terms (|g| ~ 1): its error is absolute, not relative to a small m.
      CHECK(opt.exp_avg(i)[k] == Approx(wm[k]).epsilon(1e-6).margin(1e-7));
      CHECK(opt.exp_avg_sq(i)[k] == Approx(wv[k]).epsilon(1e-6).margin(1e-12));
      max_dm = std::max(max_dm, double(std::abs(opt.exp_avg(i)[k] - wm[k])));
      max_dp = std::max(max_dp, double(std::abs(s.value(i)[k] - want[k])));
    }
  }
  INFO("max |m - torch| " << max_dm << ", max |theta - torch| " << max_dp);
  CHECK(max_dm < 1e-7);
  CHECK(max_dp < 1e-6);
}

TEST_CASE("AdamW: clip_grad_norm is clip_grad_norm_ over touched parameters", "[adamw]") {
  ParamStore<double> s;
  make_store(s);
  AdamW<double> opt(s);
  s.zero_grad();
  give_grad(s, 0, std::vector<double>{3.0, 4.0});
  s.grad(1)[0] = 100.0;  // never reached by backward: not touched, so neither counted nor scaled
  CHECK(opt.clip_grad_norm(10.0) == Approx(5.0).epsilon(1e-15));
  CHECK(s.grad(0)[0] == 3.0);  // 10 / (5 + 1e-6) > 1: untouched
  const double norm = opt.clip_grad_norm(1.0);
  CHECK(norm == Approx(5.0).epsilon(1e-15));
  CHECK(s.grad(0)[0] == Approx(3.0 / (5.0 + 1e-6)).epsilon(1e-15));
  CHECK(s.grad(0)[1] == Approx(4.0 / (5.0 + 1e-6)).epsilon(1e-15));
  CHECK(s.grad(1)[0] == 100.0);

  s.zero_grad();
  give_grad(s, 0, std::vector<double>{std::numeric_limits<double>::quiet_NaN(), 1.0});
  CHECK(std::isnan(opt.clip_grad_norm(1.0)));
  CHECK(std::isnan(s.grad(0)[1]));
}

TEST_CASE("AdamW: exported state resumes bit-identically; bad state is refused", "[adamw]") {
  ParamStore<float> a, b;
  make_store(a);
  make_store(b);
  AdamWOptions o;
  o.lr = 0.05;
  AdamW<float> oa(a, o);
  run_step(a, oa, 0);
  run_step(a, oa, 1);
  // b resumes from a's values and optimizer state, as a checkpoint would carry them.
  std::copy(a.values(), a.values() + a.numel(), b.values());
  AdamW<float> ob(b, o);
  ob.import_state(oa.export_state());
  CHECK(ob.step_count(1) == 1);
  run_step(a, oa, 2);
  run_step(b, ob, 2);
  for (int64_t k = 0; k < a.numel(); ++k) CHECK(a.values()[k] == b.values()[k]);
  for (int i = 0; i < 2; ++i) {
    CHECK(oa.exp_avg(i)[0] == ob.exp_avg(i)[0]);
    CHECK(oa.exp_avg_sq(i)[0] == ob.exp_avg_sq(i)[0]);
    CHECK(oa.step_count(i) == ob.step_count(i));
  }

  AdamW<float>::State st = oa.export_state();
  st.exp_avg.pop_back();
  CHECK_THROWS_WITH(ob.import_state(st), Contains("moments"));
  st = oa.export_state();
  st.steps[1] = -1;
  CHECK_THROWS_WITH(ob.import_state(st), Contains("'b'"));
  CHECK_THROWS_WITH(ob.set_step_count(0, -3), Contains("'w'"));
  ParamStore<float> unalloc;
  unalloc.add("x", Shape{1});
  CHECK_THROWS_WITH(AdamW<float>(unalloc), Contains("allocated"));
}

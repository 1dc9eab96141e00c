#include "core/gradcheck.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/ops.h"
#include "core/rng.h"

namespace gxl {

std::string GradcheckReport::summary() const {
  std::ostringstream os;
  char buf[512];
  for (const auto& e : entries) {
    if (e.forward)  // full precision: a forward mismatch may sit in the last digits
      std::snprintf(buf, sizeof buf, "%-56s checked %7lld  max rel err %.3e  (at %lld: op %.17g reference %.17g)\n",
                    e.name.c_str(), (long long)e.checked, e.max_err, (long long)e.worst, e.analytic, e.numeric);
    else
      std::snprintf(buf, sizeof buf, "%-56s checked %7lld  max rel err %.3e  (at %lld: analytic %.9g numeric %.9g)\n",
                    e.name.c_str(), (long long)e.checked, e.max_err, (long long)e.worst, e.analytic, e.numeric);
    os << buf;
  }
  if (has_forward)
    std::snprintf(buf, sizeof buf, "worst gradient %.3e, forward %.3e -> %s\n", max_err, forward_err,
                  ok ? "PASS" : "FAIL");
  else
    std::snprintf(buf, sizeof buf, "worst %.3e -> %s\n", max_err, ok ? "PASS" : "FAIL");
  os << buf;
  return os.str();
}

GradcheckReport gradcheck(const std::function<double(bool)>& loss, const std::vector<GradcheckTarget>& targets,
                          const GradcheckOptions& opt) {
  loss(true);
  std::vector<std::vector<double>> analytic;
  for (const auto& t : targets) analytic.emplace_back(t.grad, t.grad + t.size);
  GradcheckReport rep;
  Rng rng(opt.seed);
  for (size_t ti = 0; ti < targets.size(); ++ti) {
    const auto& t = targets[ti];
    std::vector<int64_t> idx;
    if (opt.max_per_target <= 0 || t.size <= opt.max_per_target) {
      for (int64_t i = 0; i < t.size; ++i) idx.push_back(i);
    } else {
      idx.push_back(0);
      idx.push_back(t.size - 1);
      while (int64_t(idx.size()) < opt.max_per_target) idx.push_back(int64_t(rng.next_u64() % uint64_t(t.size)));
    }
    GradcheckEntry e;
    e.name = t.name;
    for (int64_t i : idx) {
      const double x0 = t.value[i];
      t.value[i] = x0 + opt.eps;
      const double lp = loss(false);
      t.value[i] = x0 - opt.eps;
      const double lm = loss(false);
      t.value[i] = x0;
      const double num = (lp - lm) / (2 * opt.eps);
      const double ana = analytic[ti][size_t(i)];
      double err = std::abs(ana - num) / std::max({1.0, std::abs(ana), std::abs(num)});
      if (!std::isfinite(ana) || !std::isfinite(num)) err = INFINITY;
      ++e.checked;
      if (opt.keep_worst > 0) e.worst_elements.push_back({i, ana, num, err});
      if (err > e.max_err || e.worst < 0) {
        e.max_err = err;
        e.worst = i;
        e.analytic = ana;
        e.numeric = num;
      }
    }
    if (opt.keep_worst > 0) {  // stable: ties keep index order
      auto& w = e.worst_elements;
      std::stable_sort(w.begin(), w.end(), [](const auto& a, const auto& b) { return a.err > b.err; });
      if (int64_t(w.size()) > opt.keep_worst) w.resize(size_t(opt.keep_worst));
    }
    rep.max_err = std::max(rep.max_err, e.max_err);
    rep.entries.push_back(e);
  }
  rep.ok = rep.max_err <= opt.tol;
  return rep;
}

std::vector<GradcheckTarget> param_targets(ParamStore<double>& store) {
  std::vector<GradcheckTarget> t;
  for (int i = 0; i < store.size(); ++i)
    t.push_back({store.entry(i).name, store.value(i), store.grad(i), store.entry(i).shape.numel()});
  return t;
}

GradcheckReport check_op(const OpUnderTest& op, const std::vector<Shape>& shapes, std::vector<std::vector<double>> init,
                         const GradcheckOptions& opt) {
  return check_op(op, shapes, OpReference{}, std::move(init), opt);
}

GradcheckReport check_op(const OpUnderTest& op, const std::vector<Shape>& shapes, const OpReference& reference,
                         std::vector<std::vector<double>> init, const GradcheckOptions& opt) {
  Rng rng(opt.seed);
  std::vector<std::vector<double>> values(shapes.size()), grads(shapes.size());
  for (size_t i = 0; i < shapes.size(); ++i) {
    const int64_t n = shapes[i].numel();
    if (i < init.size() && !init[i].empty()) {
      GXL_CHECK(int64_t(init[i].size()) == n, "check_op: init ", i, " has ", init[i].size(), " values for shape ",
                shapes[i].str());
      values[i] = init[i];
    } else {
      values[i].resize(size_t(n));
      for (auto& v : values[i]) v = rng.uniform(-1, 1);
    }
    grads[i].assign(size_t(n), 0.0);
  }
  std::vector<double> proj;
  Tape<double> tape;
  auto loss = [&](bool with_backward) {
    tape.clear();
    std::vector<Var<double>> in;
    for (size_t i = 0; i < shapes.size(); ++i) in.push_back(tape.input(shapes[i], values[i].data(), true));
    Var<double> out = op(in);
    if (proj.empty()) {  // fixed projection, drawn once
      Rng pr(opt.seed ^ 0x5DEECE66Dull);
      proj.resize(size_t(out.numel()));
      for (auto& v : proj) v = pr.uniform(-1, 1);
    }
    GXL_CHECK(int64_t(proj.size()) == out.numel(), "check_op: output size changed between evaluations");
    Var<double> l = sum(mul(out, tape.input(out.shape(), proj.data(), false)));
    if (with_backward) {
      tape.backward(l);
      for (size_t i = 0; i < shapes.size(); ++i) {
        const double* g = in[i].grad();
        for (size_t k = 0; k < grads[i].size(); ++k) grads[i][k] = g ? g[k] : 0.0;
      }
    }
    return l.item();
  };
  std::vector<GradcheckTarget> targets;
  for (size_t i = 0; i < shapes.size(); ++i)
    targets.push_back(
        {"input " + std::to_string(i) + " " + shapes[i].str(), values[i].data(), grads[i].data(), shapes[i].numel()});
  if (!reference) return gradcheck(loss, targets, opt);
  // The forward at the unperturbed inputs, before gradcheck perturbs them.
  std::vector<double> got;
  {
    Tape<double> ft;
    std::vector<Var<double>> in;
    for (size_t i = 0; i < shapes.size(); ++i) in.push_back(ft.input(shapes[i], values[i].data(), false));
    Var<double> out = op(in);
    got.assign(out.data(), out.data() + out.numel());
  }
  const std::vector<double> want = reference(values);
  GradcheckReport rep = gradcheck(loss, targets, opt);
  GradcheckEntry e;
  e.forward = true;
  if (got.size() == want.size()) {
    e.name = "forward vs reference";
    for (size_t i = 0; i < got.size(); ++i) {
      const double a = got[i], r = want[i];
      double err = std::abs(a - r) / std::max(1.0, std::abs(r));
      if (a == r || (std::isnan(a) && std::isnan(r)))
        err = 0;  // equal infinities, or NaN where NaN is expected
      else if (!std::isfinite(err))
        err = INFINITY;
      ++e.checked;
      if (err > e.max_err || e.worst < 0) {
        e.max_err = err;
        e.worst = int64_t(i);
        e.analytic = a;
        e.numeric = r;
      }
    }
  } else {
    e.name = "forward vs reference: op gives " + std::to_string(got.size()) + " values, reference " +
             std::to_string(want.size());
    e.max_err = INFINITY;
  }
  rep.entries.push_back(e);
  rep.has_forward = true;
  rep.forward_err = e.max_err;
  rep.ok = rep.ok && e.max_err <= opt.forward_tol;
  return rep;
}

}  // namespace gxl

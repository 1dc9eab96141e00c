// Chapter 3 (docs/internals/03-one-op.md) and "Add your own op" (docs/internals/add-your-own-op.md):
// a new op written from scratch, softplus(x) = log(1 + e^x), with its gradient check, and a deliberately
// wrong backward that the same check catches.
//
// Derivation: d/dx log(1 + e^x) = e^x / (1 + e^x) = sigmoid(x). From the output y: e^y = 1 + e^x, so
// sigmoid(x) = 1 - e^-y. The forward uses max(x, 0) + log1p(e^-|x|), which never overflows.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/elementwise.h"
#include "core/gradcheck.h"
#include "core/ops.h"

// Its own namespace, so that the example still builds once softplus is added to the engine itself
// (docs/internals/add-your-own-op.md). GXL_ELEMENTWISE works in any namespace that sees gxl::Var.
namespace tutorial {
using gxl::Var;

struct SoftplusOp {
  static constexpr const char* name = "softplus";
  template <class T>
  static T f(T x) {
    return std::max(x, T(0)) + std::log1p(std::exp(-std::abs(x)));
  }
  template <class T>
  static T backward(T x, T y, T g) {  // d softplus = sigmoid(x) = 1 - e^-y
    return g * (T(1) - std::exp(-y));
  }
};
GXL_ELEMENTWISE(SoftplusOp, softplus)

// The same op with a sign slip in the derivative: sigmoid(-x) instead of sigmoid(x).
struct WrongSoftplusOp {
  static constexpr const char* name = "softplus_wrong";
  template <class T>
  static T f(T x) {
    return SoftplusOp::f(x);
  }
  template <class T>
  static T backward(T x, T y, T g) {  // WRONG on purpose: 1 / (1 + e^x) = sigmoid(-x)
    return g / (T(1) + std::exp(x));
  }
};
GXL_ELEMENTWISE(WrongSoftplusOp, softplus_wrong)

}  // namespace tutorial

using namespace gxl;
using Inputs = std::vector<Var<double>>;

// One line per entry of a report. A correct backward's error is round-off (~1e-10, its last digits depend on
// the CPU), so it prints as "< 1e-8"; a wrong one prints its value.
void print(const char* title, const GradcheckReport& r) {
  std::printf("%s\n", title);
  for (const auto& e : r.entries) {
    if (e.max_err < 1e-8) {  // round-off: neither the value nor where it peaks is stable across CPUs
      std::printf("  %-22s %lld elements, worst error < 1e-8\n", e.name.c_str(), (long long)e.checked);
      continue;
    }
    std::printf("  %-22s %lld elements, worst error %.3f (element %lld: %s %.6f, %s %.6f)\n", e.name.c_str(),
                (long long)e.checked, e.max_err, (long long)e.worst, e.forward ? "op" : "analytic", e.analytic,
                e.forward ? "reference" : "numeric", e.numeric);
  }
  std::printf("  -> %s\n", r.ok ? "PASS" : "FAIL");
}

int main() {
  // The reference: a plain double computation, independent of the engine.
  const OpReference ref = [](const std::vector<std::vector<double>>& in) {
    std::vector<double> out;
    for (double v : in[0]) out.push_back(std::log(1 + std::exp(v)));
    return out;
  };
  const Shape s{2, 3};
  // Inputs U(-1, 1); the loss is sum(softplus(x) * r) for a fixed random r, so every dL/dx_i = r_i sigmoid(x_i).
  const GradcheckReport good = check_op([](Inputs& x) { return tutorial::softplus(x[0]); }, {s}, ref);
  print("softplus, correct backward:", good);
  const GradcheckReport bad = check_op([](Inputs& x) { return tutorial::softplus_wrong(x[0]); }, {s}, ref);
  print("softplus_wrong, backward with a sign slip:", bad);

  // Large |x| where the naive log(1 + e^x) overflows in float: the stable forward stays finite.
  Tape<float> t;
  const float big[] = {-100.f, 0.f, 100.f};
  Var<float> y = tutorial::softplus(t.input({3}, big, false));
  std::printf("softplus(-100, 0, 100) in float = %g %g %g\n", double(y.data()[0]), double(y.data()[1]),
              double(y.data()[2]));

  const bool ok = good.ok && !bad.ok && std::isfinite(y.data()[2]);
  std::printf("%s\n", ok ? "the check passes the right backward and catches the wrong one" : "UNEXPECTED");
  return ok ? 0 : 1;
}

// Gradient checking against central finite differences, in double precision. Public API: the op tests,
// the layer and model tests and `gesturexl gradcheck` all use it.
//
// Metric per element: err = |analytic - numeric| / max(1, |analytic|, |numeric|), numeric =
// (L(x + eps) - L(x - eps)) / (2 eps). With eps = 1e-6 in double, truncation error is ~eps^2 and round-off
// ~1e-16 |L| / eps, so a correct backward lands near 1e-9 and the default tolerance is 1e-6 (tighter than
// PyTorch's gradcheck, atol 1e-5 / rtol 1e-3). Callers keep gradients O(1) (random projections of the
// output) so that the absolute floor of 1 cannot hide a wrong small gradient.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/param_store.h"
#include "core/shape.h"
#include "core/tape.h"

namespace gxl {

struct GradcheckTarget {
  std::string name;
  double* value;       // perturbed in place (restored afterwards)
  const double* grad;  // the analytic gradient, filled by loss(true)
  int64_t size;
};

struct GradcheckOptions {
  double eps = 1e-6;
  double tol = 1e-6;
  int64_t max_per_target = 0;  // 0 = every element; else a seeded sample (first and last always included)
  uint64_t seed = 1;
  // check_op with a reference: forward error |op - ref| / max(1, |ref|) per output element. Both are double;
  // only the summation order may differ, so a correct forward lands near 1e-16.
  double forward_tol = 1e-12;
  int64_t keep_worst = 0;  // > 0: each gradient entry also lists its keep_worst worst elements (for teaching)
};

struct GradcheckElement {
  int64_t index;  // flat index into the target
  double analytic, numeric, err;
};

struct GradcheckEntry {
  std::string name;
  bool forward = false;  // the forward-vs-reference entry: analytic = the op's value, numeric = the reference
  int64_t checked = 0;
  double max_err = 0;
  int64_t worst = -1;
  double analytic = 0, numeric = 0;              // at the worst element
  std::vector<GradcheckElement> worst_elements;  // with keep_worst: the worst first
};

struct GradcheckReport {
  std::vector<GradcheckEntry> entries;
  double max_err = 0;           // of the gradients
  bool has_forward = false;     // check_op ran with a reference
  double forward_err = 0;       // worst forward error against it (INFINITY if the sizes differ)
  bool ok = true;               // gradients within tol and, with a reference, the forward within forward_tol
  std::string summary() const;  // one line per entry: name, checked, worst error, the two values
};

// loss(true) must reset the targets' gradients, build the graph, run backward and return the loss;
// loss(false) only returns the loss. Both must be deterministic (fixed dropout masks, fixed inputs).
GradcheckReport gradcheck(const std::function<double(bool with_backward)>& loss,
                          const std::vector<GradcheckTarget>& targets, const GradcheckOptions& opt = {});

// Every tensor of a ParamStore as a target (name = the parameter's name).
std::vector<GradcheckTarget> param_targets(ParamStore<double>& store);

// Checks an op: inputs of the given shapes (values from init, or U(-1, 1) from the seed when init is
// empty) become leaves; the output is scalarised as sum(out * r) with a fixed random r; every input
// element is checked.
using OpUnderTest = std::function<Var<double>(std::vector<Var<double>>& inputs)>;
GradcheckReport check_op(const OpUnderTest& op, const std::vector<Shape>& shapes,
                         std::vector<std::vector<double>> init = {}, const GradcheckOptions& opt = {});
// The same, and the op's forward value is also compared with reference(inputs): a plain double-precision
// computation of the flat row-major output from the flat inputs, written independently of the engine. A
// mismatch (or a different output size) adds a failing "forward vs reference" entry.
using OpReference = std::function<std::vector<double>(const std::vector<std::vector<double>>& inputs)>;
GradcheckReport check_op(const OpUnderTest& op, const std::vector<Shape>& shapes, const OpReference& reference,
                         std::vector<std::vector<double>> init = {}, const GradcheckOptions& opt = {});

}  // namespace gxl

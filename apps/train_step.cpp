#include "apps/train_step.h"

#include <cmath>

namespace gxl::app {

namespace {

// Names of the parameters holding a non-finite value ("" if none): a poisoned weight shows up as a 'param'
// leaf in Tape::find_nonfinite, which carries no name.
std::string nonfinite_params(const ParamStore<float>& ps) {
  std::string names;
  for (int i = 0; i < ps.size(); ++i) {
    const float* v = ps.value(i);
    const int64_t n = ps.entry(i).shape.numel();
    for (int64_t k = 0; k < n; ++k)
      if (!std::isfinite(v[k])) {
        names += (names.empty() ? "" : ", ") + ("'" + ps.entry(i).name + "'");
        break;
      }
  }
  return names;
}

// The step again from `before`, with the checked backward; what it found.
std::string rerun_checked(Tape<float>& tape, const StepModel& m, const Batch& b, const StepRewind& before,
                          Memory<float>& mem, Rng& dropout) {
  tape.clear();
  m.model.params().zero_grad();
  mem = before.mem;
  dropout.counter = before.dropout_counter;
  tape.set_check_gradients(true);
  std::string what = "the checked re-run of the step found no non-finite gradient";
  try {
    compute_gradients(tape, m, b, mem, dropout);
  } catch (const Error& e) {
    what = e.what();
  }
  tape.set_check_gradients(false);
  m.model.params().zero_grad();
  return what;
}

}  // namespace

StepLoss compute_gradients(Tape<float>& tape, const StepModel& m, const Batch& b, Memory<float>& mem, Rng& dropout) {
  for (int64_t l : b.restart) mem.reset_lane(l);
  const int64_t B = b.lanes, Q = b.frames, P = int64_t(b.target.size()) / (B * Q), A = int64_t(b.active.size());
  Context<float> ctx{tape, m.model.params(), dropout, true};
  Var<float> y = m.model.forward(ctx, b.input(), mem);
  Var<float> target = tape.input({B, Q, P}, b.target.data(), false);
  if (A < B) {  // idle lanes take no part in the loss
    y = reshape(index_select(reshape(y, Shape{B, Q * P}), b.active), Shape{A, Q, P});
    target = reshape(index_select(reshape(target, Shape{B, Q * P}), b.active), Shape{A, Q, P});
  }
  FkLossTerms<float> l = fk_loss(y, target, m.pose_stats, b.skeletons, m.loss, b.fingers);
  tape.backward(l.total);
  return {l.total.item(), l.rot.item(), l.pos.item(), l.vel.item(), l.acc.item(), l.kin.item()};
}

double apply_gradients(const StepModel& m, double loss) {
  const double norm = m.adam.clip_grad_norm(m.clip > 0 ? m.clip : INFINITY);
  if (std::isfinite(loss) && std::isfinite(norm)) m.adam.step();
  m.model.params().zero_grad();
  return norm;
}

StepResult train_step(Tape<float>& tape, const StepModel& m, const Batch& b, Memory<float>& mem, Rng& dropout,
                      StepRewind& before) {
  before.mem = mem;  // same sizes every step: a copy into the same buffers
  before.dropout_counter = dropout.counter;
  StepResult r;
  r.loss = compute_gradients(tape, m, b, mem, dropout);
  r.grad_norm = apply_gradients(m, r.loss.total);
  if (!std::isfinite(r.loss.total)) {
    const std::string where = tape.find_nonfinite(), params = nonfinite_params(m.model.params());
    r.nonfinite = "first non-finite: " + (where.empty() ? std::string("none on the tape") : where);
    if (!params.empty()) r.nonfinite += " (non-finite parameters: " + params + ")";
  } else if (!std::isfinite(r.grad_norm)) {
    r.nonfinite = "re-run with checked backward: " + rerun_checked(tape, m, b, before, mem, dropout);
  }
  tape.clear();
  return r;
}

}  // namespace gxl::app

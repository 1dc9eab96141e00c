// What a layer's forward needs besides its inputs: the tape, the parameters, the dropout stream, the mode.
#pragma once
#include "core/param_store.h"
#include "core/rng.h"
#include "core/tape.h"

namespace gxl {

template <class T>
struct Context {
  Tape<T>& tape;
  ParamStore<T>& params;
  Rng& rng;       // dropout masks; advances by the number of elements dropped
  bool training;  // dropout on/off
  Var<T> p(int index) const { return params.var(tape, index); }
};

}  // namespace gxl

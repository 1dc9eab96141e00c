// The tape: reverse-mode autodiff as a vector of nodes in creation order, replayed backwards.
//
// Contract:
// - Every op appends one Node holding its output value; creation order is a topological order, so
//   backward() is a reverse loop over the vector: no recursion, no graph search.
// - A node's backward reads its output gradient and ADDS into its inputs' gradients (never assigns),
//   so a value used twice, or a gradient pre-filled by the caller, sums correctly.
// - Values, gradients and saved state live in the tape's arena. clear() frees the whole graph at once
//   (memory is kept for the next step) and invalidates every Var made before it.
// - Parameters enter through param(): their values and gradients live outside the tape (in a
//   ParamStore), so they survive clear().
// - Templated on the scalar: Tape<float> trains, Tape<double> runs gradient checks, same code.
#pragma once
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <new>
#include <string>
#include <type_traits>
#include <vector>

#include "core/arena.h"
#include "core/shape.h"

namespace gxl {

template <class T>
class Tape;

// A handle to one node of one tape generation. Cheap to copy.
template <class T>
struct Var {
  Tape<T>* tape = nullptr;
  int32_t id = -1;
  uint32_t gen = 0;

  bool valid() const { return tape != nullptr; }
  const Shape& shape() const;
  int64_t numel() const { return shape().numel(); }
  T* data() const;
  T* grad() const;  // nullptr until a gradient reaches this node
  T item() const;   // value of a one-element tensor
  bool requires_grad() const;
};

template <class T>
struct Node {
  using BackwardFn = void (*)(Tape<T>&, Node<T>&);
  const char* op = "";
  Shape shape;
  T* val = nullptr;
  T* grad = nullptr;
  const int32_t* in = nullptr;  // input node ids (in the arena)
  int n_in = 0;
  BackwardFn backward = nullptr;
  bool requires_grad = false;
  bool* touched = nullptr;     // parameters: set once any gradient reaches them
  const char* name = nullptr;  // parameters: the name in the ParamStore (for error messages)
  // The op's typed saved state (Tape::save / Tape::saved): a struct in the arena and the tag of its type.
  void* state = nullptr;
  const void* state_type = nullptr;
};

// One distinct address per saved-state type: the tag saved<S>() checks.
template <class S>
inline constexpr char kStateTag = 0;

template <class T>
class Tape {
 public:
  Tape() {
    nodes_.reserve(1024);
    free_.reserve(64);
  }
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;

  // Leaves.
  Var<T> input(const Shape& s, const T* data, bool requires_grad);  // copies data
  Var<T> zeros(const Shape& s, bool requires_grad = false);
  Var<T> param(T* value, T* grad, const Shape& s, bool* touched = nullptr, const char* name = nullptr);  // no copy

  // Used by ops: makes a node with an uninitialised output of shape s. The node records a backward
  // only if grad mode is on and some input requires a gradient.
  Var<T> make(const char* op, const Shape& s, std::initializer_list<Var<T>> inputs,
              typename Node<T>::BackwardFn backward);
  Var<T> make(const char* op, const Shape& s, const Var<T>* inputs, int n_inputs,
              typename Node<T>::BackwardFn backward);

  // Typed saved state: save<S>(v) puts a value-initialised S in the arena and ties it to v's node; an op's
  // backward reads it with saved<S>(node), which fails loudly if the node holds no S. S must be trivially
  // destructible (the arena runs no destructors); pointers inside it may point into the arena.
  template <class S>
  S& save(const Var<T>& v) {
    static_assert(std::is_trivially_destructible_v<S>, "saved state lives in the arena: no destructors");
    static_assert(alignof(S) <= 64, "the arena aligns to 64 bytes");
    Node<T>& n = node(v);
    GXL_CHECK(!n.state, "tape: op '", n.op, "' saved its state twice");
    S* s = new (arena_.alloc(sizeof(S))) S{};
    n.state = s;
    n.state_type = &kStateTag<S>;
    return *s;
  }
  template <class S>
  static const S& saved(const Node<T>& n) {
    GXL_CHECK(n.state && n.state_type == &kStateTag<S>, "tape: op '", n.op,
              "' reads a saved state of another type (or none)");
    return *static_cast<const S*>(n.state);
  }

  // Scratch memory in the arena, valid until clear().
  template <class U = T>
  U* alloc(int64_t n) {
    return static_cast<U*>(arena_.alloc(sizeof(U) * size_t(n)));
  }

  Node<T>& node(const Var<T>& v);
  Node<T>& node(int32_t id) { return nodes_[size_t(id)]; }
  // Gradient buffer of a node, created zero-filled on first use (from the recycled buffers if one of the
  // same size is free, else from the arena).
  T* grad_of(int32_t id);
  T* grad_of(const Var<T>& v) {
    node(v);
    return grad_of(v.id);
  }
  // The same buffer without the zero fill when it is new (fresh = true): the caller then writes every element
  // (e.g. a gemm with beta = 0) instead of adding; fresh = false: add as usual.
  T* grad_of(int32_t id, bool& fresh);

  // Reverse sweep from a one-element output (seed 1), or from any output with an explicit seed.
  // A non-leaf node's gradient is dead once its own backward has run (every consumer ran before it), so its
  // buffer is recycled for later gradients and grad() of that node reads nullptr afterwards. Gradients of
  // leaves (inputs, parameters) and of the output itself are kept.
  void backward(const Var<T>& loss);
  void backward(const Var<T>& out, const T* seed);
  // Frees the graph; parameters and their gradients are untouched.
  void clear();

  // Checked backward: after each node's backward, every gradient it wrote is scanned, and the first
  // non-finite one throws an Error naming that op (and the parameter, if the gradient is a parameter's).
  // A NaN then points at the op that made it, not at the leaf it reached. Off by default: it reads every
  // gradient once more per consumer, so the trainer turns it on only to re-run a step that went wrong.
  void set_check_gradients(bool on) { check_gradients_ = on; }
  bool check_gradients() const { return check_gradients_; }

  bool grad_enabled() const { return grad_enabled_; }
  void set_grad_enabled(bool on) { grad_enabled_ = on; }
  size_t size() const { return nodes_.size(); }
  uint32_t generation() const { return gen_; }
  const Arena& arena() const { return arena_; }
  // Bytes of gradient buffers taken from the arena in this graph (recycled ones are not counted again).
  size_t grad_arena_bytes() const { return grad_arena_bytes_; }
  // "op #i 'name' shape" of the first node whose value (then gradient) is NaN or Inf, or "".
  std::string find_nonfinite() const;

 private:
  std::vector<Node<T>> nodes_;
  Arena arena_{size_t(64) << 20};
  uint32_t gen_ = 1;
  bool grad_enabled_ = true;
  bool backward_done_ = false;
  bool check_gradients_ = false;
  void check_inputs_finite(int32_t id) const;
  Var<T> push(Node<T>&& n);
  // Recycled gradient buffers: one intrusive list per exact byte size (the next pointer lives in the block).
  // Transformer layers repeat a few shapes, so exact sizes match well; the vector keeps its capacity across
  // clear(), so steady-state steps allocate nothing.
  struct FreeList {
    size_t bytes;
    void* head;
  };
  std::vector<FreeList> free_;
  size_t grad_arena_bytes_ = 0;
  void* take_free(size_t bytes);
  void give_free(void* p, size_t bytes);
};

// Scoped no-grad: ops inside build no backward (evaluation, memory updates).
template <class T>
class NoGradGuard {
 public:
  explicit NoGradGuard(Tape<T>& t) : t_(t), prev_(t.grad_enabled()) { t.set_grad_enabled(false); }
  ~NoGradGuard() { t_.set_grad_enabled(prev_); }
  NoGradGuard(const NoGradGuard&) = delete;
  NoGradGuard& operator=(const NoGradGuard&) = delete;

 private:
  Tape<T>& t_;
  bool prev_;
};

// A copy of v's value as a new leaf without history: gradients stop here.
template <class T>
Var<T> detach(const Var<T>& v);

// ---- inline Var accessors ----
template <class T>
const Shape& Var<T>::shape() const {
  return tape->node(*this).shape;
}
template <class T>
T* Var<T>::data() const {
  return tape->node(*this).val;
}
template <class T>
T* Var<T>::grad() const {
  return tape->node(*this).grad;
}
template <class T>
bool Var<T>::requires_grad() const {
  return tape->node(*this).requires_grad;
}
template <class T>
T Var<T>::item() const {
  GXL_CHECK(numel() == 1, "item: tensor of shape ", shape().str(), " is not a single value");
  return data()[0];
}

}  // namespace gxl

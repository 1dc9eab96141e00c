#include "core/tape.h"

#include <cmath>
#include <sstream>

namespace gxl {

template <class T>
Var<T> Tape<T>::push(Node<T>&& n) {
  nodes_.push_back(std::move(n));
  return Var<T>{this, int32_t(nodes_.size() - 1), gen_};
}

template <class T>
Node<T>& Tape<T>::node(const Var<T>& v) {
  GXL_CHECK(v.tape == this, "tape: Var belongs to another tape");
  GXL_CHECK(v.gen == gen_, "tape: Var #", v.id, " is from a cleared tape (generation ", v.gen, ", now ", gen_,
            "); rebuild the graph after clear()");
  GXL_CHECK(v.id >= 0 && size_t(v.id) < nodes_.size(), "tape: Var id ", v.id, " out of range");
  return nodes_[size_t(v.id)];
}

template <class T>
Var<T> Tape<T>::input(const Shape& s, const T* data, bool requires_grad) {
  for (int i = 0; i < s.nd; ++i) GXL_CHECK(s.d[i] >= 0, "tape input: bad shape ", s.str());
  Node<T> n;
  n.op = "input";
  n.shape = s;
  n.val = alloc(s.numel());
  if (data)
    std::memcpy(n.val, data, sizeof(T) * size_t(s.numel()));
  else
    std::memset(n.val, 0, sizeof(T) * size_t(s.numel()));
  n.requires_grad = requires_grad;
  return push(std::move(n));
}

template <class T>
Var<T> Tape<T>::zeros(const Shape& s, bool requires_grad) {
  return input(s, nullptr, requires_grad);
}

template <class T>
Var<T> Tape<T>::param(T* value, T* grad, const Shape& s, bool* touched, const char* name) {
  Node<T> n;
  n.op = "param";
  n.name = name;
  n.shape = s;
  n.val = value;
  n.grad = grad_enabled_ ? grad : nullptr;
  n.requires_grad = grad_enabled_ && grad != nullptr;
  n.touched = touched;
  return push(std::move(n));
}

template <class T>
Var<T> Tape<T>::make(const char* op, const Shape& s, const Var<T>* inputs, int n_inputs,
                     typename Node<T>::BackwardFn backward) {
  Node<T> n;
  n.op = op;
  n.shape = s;
  n.val = alloc(s.numel());
  int32_t* ids = alloc<int32_t>(n_inputs);
  bool rg = false;
  for (int i = 0; i < n_inputs; ++i) {
    Node<T>& in = node(inputs[i]);
    ids[i] = inputs[i].id;
    rg = rg || in.requires_grad;
  }
  n.in = ids;
  n.n_in = n_inputs;
  n.requires_grad = grad_enabled_ && rg;
  n.backward = n.requires_grad ? backward : nullptr;
  return push(std::move(n));
}

template <class T>
Var<T> Tape<T>::make(const char* op, const Shape& s, std::initializer_list<Var<T>> inputs,
                     typename Node<T>::BackwardFn backward) {
  return make(op, s, inputs.begin(), int(inputs.size()), backward);
}

template <class T>
void* Tape<T>::take_free(size_t bytes) {
  for (auto& f : free_)
    if (f.bytes == bytes) {
      void* p = f.head;
      if (p) std::memcpy(&f.head, p, sizeof(void*));
      return p;
    }
  return nullptr;
}

template <class T>
void Tape<T>::give_free(void* p, size_t bytes) {
  for (auto& f : free_)
    if (f.bytes == bytes) {
      std::memcpy(p, &f.head, sizeof(void*));
      f.head = p;
      return;
    }
  std::memset(p, 0, sizeof(void*));
  free_.push_back({bytes, p});
}

template <class T>
T* Tape<T>::grad_of(int32_t id, bool& fresh) {
  Node<T>& n = nodes_[size_t(id)];
  if (n.touched) *n.touched = true;
  fresh = !n.grad;
  if (fresh) {
    const size_t bytes = sizeof(T) * size_t(n.shape.numel());
    void* p = bytes >= sizeof(void*) ? take_free(bytes) : nullptr;
    if (!p) {
      p = arena_.alloc(bytes);
      grad_arena_bytes_ += bytes;
    }
    n.grad = static_cast<T*>(p);
  }
  return n.grad;
}

template <class T>
T* Tape<T>::grad_of(int32_t id) {
  bool fresh = false;
  T* g = grad_of(id, fresh);
  if (fresh) std::memset(g, 0, sizeof(T) * size_t(nodes_[size_t(id)].shape.numel()));
  return g;
}

template <class T>
void Tape<T>::backward(const Var<T>& loss) {
  GXL_CHECK(node(loss).shape.numel() == 1, "backward: output of shape ", node(loss).shape.str(),
            " is not a single value; pass a seed gradient");
  T one = T(1);
  backward(loss, &one);
}

template <class T>
void Tape<T>::backward(const Var<T>& out, const T* seed) {
  Node<T>& root = node(out);
  GXL_CHECK(!backward_done_, "backward: this graph was already back-propagated; clear() the tape and rebuild it");
  GXL_CHECK(root.requires_grad, "backward: output '", root.op,
            "' does not require a gradient (no parameter or "
            "input with requires_grad reaches it, or it was built under no-grad)");
  backward_done_ = true;
  T* g = grad_of(out.id);
  const int64_t n = root.shape.numel();
  for (int64_t i = 0; i < n; ++i) g[i] += seed[i];
  for (int32_t i = out.id; i >= 0; --i) {
    Node<T>& nd = nodes_[size_t(i)];
    if (!nd.backward || !nd.grad) continue;
    nd.backward(*this, nd);
    if (check_gradients_) check_inputs_finite(i);
    const size_t bytes = sizeof(T) * size_t(nd.shape.numel());
    if (i != out.id && bytes >= sizeof(void*)) {  // consumers ran before: nobody reads this gradient again
      give_free(nd.grad, bytes);
      nd.grad = nullptr;
    }
  }
}

template <class T>
void Tape<T>::check_inputs_finite(int32_t id) const {
  const Node<T>& nd = nodes_[size_t(id)];
  for (int k = 0; k < nd.n_in; ++k) {
    const Node<T>& in = nodes_[size_t(nd.in[k])];
    if (!in.grad) continue;
    const int64_t n = in.shape.numel();
    for (int64_t e = 0; e < n; ++e) {
      if (std::isfinite(in.grad[e])) continue;
      std::ostringstream os;
      os << "non-finite gradient (" << in.grad[e] << ") made by the backward of op #" << id << " '" << nd.op << "' "
         << nd.shape.str() << ", into its input " << k << ": op #" << nd.in[k] << " '" << in.op << "'";
      if (in.name) os << " '" << in.name << "'";
      os << " " << in.shape.str() << " at element " << e;
      throw Error(os.str());
    }
  }
}

template <class T>
void Tape<T>::clear() {
  nodes_.clear();
  arena_.reset();
  free_.clear();  // the blocks were arena memory; the vector keeps its capacity
  grad_arena_bytes_ = 0;
  ++gen_;
  backward_done_ = false;
}

template <class T>
std::string Tape<T>::find_nonfinite() const {
  auto bad = [](const T* p, int64_t n) {
    for (int64_t k = 0; k < n; ++k)
      if (!std::isfinite(p[k])) return true;
    return false;
  };
  for (int pass = 0; pass < 2; ++pass)
    for (size_t i = 0; i < nodes_.size(); ++i) {
      const Node<T>& n = nodes_[i];
      const T* p = pass == 0 ? n.val : n.grad;
      if (p && bad(p, n.shape.numel())) {
        std::ostringstream os;
        os << (pass == 0 ? "value" : "gradient") << " of op #" << i << " '" << n.op << "' " << n.shape.str();
        return os.str();
      }
    }
  return "";
}

template <class T>
Var<T> detach(const Var<T>& v) {
  return v.tape->input(v.shape(), v.data(), false);
}

template class Tape<float>;
template class Tape<double>;
template Var<float> detach(const Var<float>&);
template Var<double> detach(const Var<double>&);

}  // namespace gxl

#include "core/torch_checkpoint.h"

#include <zip.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <utility>

#include "core/error.h"

namespace gxl {

int64_t TorchTensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

int torch_dtype_size(const std::string& d) {
  if (d == "F64" || d == "I64") return 8;
  if (d == "F32" || d == "I32") return 4;
  if (d == "F16" || d == "BF16" || d == "I16") return 2;
  if (d == "I8" || d == "U8" || d == "BOOL") return 1;
  return 0;
}

namespace {

// torch.<Type>Storage -> dtype name.
std::string storage_dtype(const std::string& global) {
  static const std::pair<const char*, const char*> kTypes[] = {
      {"torch.FloatStorage", "F32"},     {"torch.DoubleStorage", "F64"}, {"torch.HalfStorage", "F16"},
      {"torch.BFloat16Storage", "BF16"}, {"torch.LongStorage", "I64"},   {"torch.IntStorage", "I32"},
      {"torch.ShortStorage", "I16"},     {"torch.CharStorage", "I8"},    {"torch.ByteStorage", "U8"},
      {"torch.BoolStorage", "BOOL"}};
  for (auto& [g, d] : kTypes)
    if (global == g) return d;
  return "";
}

// The Python values a state_dict pickle builds.
struct PyVal;
using Py = std::shared_ptr<PyVal>;
struct PyVal {
  enum Kind { None, Bool, Int, Float, Str, Tuple, List, Dict, Global, Storage, Tensor, Opaque } kind = None;
  int64_t i = 0;
  double f = 0;
  std::string s;                        // Str; Global "module.name"; Storage key
  std::string dtype;                    // Storage
  int64_t numel = 0;                    // Storage
  std::vector<Py> items;                // Tuple, List
  std::vector<std::pair<Py, Py>> dict;  // Dict, insertion order
  TorchTensorInfo tensor;               // Tensor
};

Py make(PyVal::Kind k) {
  auto p = std::make_shared<PyVal>();
  p->kind = k;
  return p;
}

class Unpickler {
 public:
  Unpickler(const std::string& file, const std::vector<uint8_t>& b) : file_(file), b_(b) {}

  Py run() {
    while (true) {
      GXL_CHECK(pos_ < b_.size(), file_, ": data.pkl ends without STOP");
      const size_t at = pos_;
      const uint8_t op = b_[pos_++];
      switch (op) {
        case 0x80:
          u8();
          break;  // PROTO
        case 0x95:
          take(8);
          break;  // FRAME
        case '}':
          push(make(PyVal::Dict));
          break;
        case ']':
          push(make(PyVal::List));
          break;
        case ')':
          push(make(PyVal::Tuple));
          break;
        case '(':
          marks_.push_back(stack_.size());
          break;
        case 'X':
          str(u32());
          break;  // BINUNICODE
        case 0x8c:
          str(u8());
          break;  // SHORT_BINUNICODE
        case 'T':
          str(u32());
          break;  // BINSTRING
        case 'U':
          str(u8());
          break;  // SHORT_BINSTRING
        case 'q':
          memo(u8());
          break;  // BINPUT
        case 'r':
          memo(u32());
          break;  // LONG_BINPUT
        case 0x94:
          memo(memo_.size());
          break;  // MEMOIZE
        case 'h':
          get(u8(), at);
          break;  // BINGET
        case 'j':
          get(u32(), at);
          break;  // LONG_BINGET
        case 'c':
          global(at);
          break;
        case 'K':
          integer(u8());
          break;  // BININT1
        case 'M':
          integer(int64_t(u8()) | (int64_t(u8()) << 8));
          break;
        case 'J':
          integer(int32_t(u32()));
          break;
        case 0x8a:
          long1(at);
          break;
        case 'G':
          binfloat();
          break;
        case 0x88:
          boolean(true);
          break;
        case 0x89:
          boolean(false);
          break;
        case 'N':
          push(make(PyVal::None));
          break;
        case 't':
          tuple_from_mark(at);
          break;
        case 0x85:
          tuple_n(1, at);
          break;
        case 0x86:
          tuple_n(2, at);
          break;
        case 0x87:
          tuple_n(3, at);
          break;
        case 'Q':
          persid(at);
          break;
        case 'R':
          reduce(at);
          break;
        case 'b':
          pop(at);
          break;  // BUILD: the state of an OrderedDict (_metadata) or a tensor is not needed
        case 's':
          setitem(at);
          break;
        case 'u':
          setitems(at);
          break;
        case 'a':
          append(at);
          break;
        case 'e':
          appends(at);
          break;
        case '.':
          GXL_CHECK(stack_.size() == 1, file_, ": data.pkl: STOP with ", stack_.size(), " values on the stack");
          return stack_.back();
        default:
          fail(file_, ": data.pkl: unsupported pickle opcode 0x", hex(op), " at byte ", at, near());
      }
    }
  }

 private:
  const std::string& file_;
  const std::vector<uint8_t>& b_;
  size_t pos_ = 0;
  std::vector<Py> stack_;
  std::vector<size_t> marks_;
  std::map<uint64_t, Py> memo_;
  std::string last_str_;  // the latest string read: the key being built, for messages

  static std::string hex(unsigned v) {
    const char* d = "0123456789abcdef";
    return std::string{d[(v >> 4) & 15], d[v & 15]};
  }
  std::string near() const { return last_str_.empty() ? "" : " (near key '" + last_str_ + "')"; }
  const uint8_t* take(size_t n) {
    GXL_CHECK(pos_ + n <= b_.size(), file_, ": data.pkl is truncated at byte ", pos_, near());
    const uint8_t* p = b_.data() + pos_;
    pos_ += n;
    return p;
  }
  uint32_t u8() { return *take(1); }
  uint32_t u32() {
    const uint8_t* p = take(4);
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
  }
  void push(Py p) { stack_.push_back(std::move(p)); }
  Py pop(size_t at) {
    GXL_CHECK(!stack_.empty() && (marks_.empty() || stack_.size() > marks_.back()), file_,
              ": data.pkl: stack underflow at byte ", at, near());
    Py p = stack_.back();
    stack_.pop_back();
    return p;
  }
  std::vector<Py> pop_mark(size_t at) {
    GXL_CHECK(!marks_.empty(), file_, ": data.pkl: no MARK at byte ", at, near());
    const size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Py> v(stack_.begin() + long(m), stack_.end());
    stack_.resize(m);
    return v;
  }
  void str(uint32_t n) {
    const uint8_t* p = take(n);
    auto v = make(PyVal::Str);
    v->s.assign(reinterpret_cast<const char*>(p), n);
    last_str_ = v->s;
    push(v);
  }
  void memo(uint64_t k) {
    GXL_CHECK(!stack_.empty(), file_, ": data.pkl: memo of an empty stack", near());
    memo_[k] = stack_.back();
  }
  void get(uint64_t k, size_t at) {
    auto it = memo_.find(k);
    GXL_CHECK(it != memo_.end(), file_, ": data.pkl: memo key ", k, " unknown at byte ", at, near());
    push(it->second);
  }
  std::string line(size_t at) {
    std::string s;
    while (true) {
      GXL_CHECK(pos_ < b_.size(), file_, ": data.pkl: unterminated GLOBAL at byte ", at);
      const char c = char(b_[pos_++]);
      if (c == '\n') return s;
      s += c;
    }
  }
  void global(size_t at) {
    auto v = make(PyVal::Global);
    const std::string mod = line(at);
    v->s = mod + "." + line(at);
    push(v);
  }
  void integer(int64_t x) {
    auto v = make(PyVal::Int);
    v->i = x;
    push(v);
  }
  void long1(size_t at) {
    const uint32_t n = u8();
    GXL_CHECK(n <= 8, file_, ": data.pkl: LONG1 of ", n, " bytes at byte ", at, " is too large", near());
    const uint8_t* p = take(n);
    uint64_t x = 0;
    for (uint32_t k = 0; k < n; ++k) x |= uint64_t(p[k]) << (8 * k);
    if (n > 0 && n < 8 && (p[n - 1] & 0x80)) x |= ~uint64_t(0) << (8 * n);  // sign-extend
    integer(int64_t(x));
  }
  void binfloat() {
    const uint8_t* p = take(8);
    uint64_t x = 0;
    for (int k = 0; k < 8; ++k) x = (x << 8) | p[k];  // big-endian
    auto v = make(PyVal::Float);
    std::memcpy(&v->f, &x, 8);
    push(v);
  }
  void boolean(bool b) {
    auto v = make(PyVal::Bool);
    v->i = b;
    push(v);
  }
  void tuple_from_mark(size_t at) {
    auto v = make(PyVal::Tuple);
    v->items = pop_mark(at);
    push(v);
  }
  void tuple_n(int n, size_t at) {
    auto v = make(PyVal::Tuple);
    v->items.resize(size_t(n));
    for (int k = n - 1; k >= 0; --k) v->items[size_t(k)] = pop(at);
    push(v);
  }
  // ('storage', torch.FloatStorage, key, location, numel)
  void persid(size_t at) {
    Py pid = pop(at);
    GXL_CHECK(pid->kind == PyVal::Tuple && pid->items.size() >= 5 && pid->items[0]->kind == PyVal::Str &&
                  pid->items[0]->s == "storage" && pid->items[1]->kind == PyVal::Global &&
                  pid->items[2]->kind == PyVal::Str && pid->items[4]->kind == PyVal::Int,
              file_, ": data.pkl: persistent id at byte ", at, " is not a torch storage", near());
    auto v = make(PyVal::Storage);
    v->dtype = storage_dtype(pid->items[1]->s);
    GXL_CHECK(!v->dtype.empty(), file_, ": data.pkl: unsupported storage type ", pid->items[1]->s, near());
    v->s = pid->items[2]->s;
    v->numel = pid->items[4]->i;
    push(v);
  }
  static std::vector<int64_t> ints(const Py& t, bool& ok) {
    std::vector<int64_t> v;
    ok = t->kind == PyVal::Tuple;
    if (!ok) return v;
    for (auto& e : t->items) {
      if (e->kind != PyVal::Int) ok = false;
      v.push_back(e->i);
    }
    return v;
  }
  void reduce(size_t at) {
    Py args = pop(at);
    Py fn = pop(at);
    GXL_CHECK(fn->kind == PyVal::Global && args->kind == PyVal::Tuple, file_, ": data.pkl: REDUCE at byte ", at,
              " of a non-global", near());
    const std::string& g = fn->s;
    if (g == "torch._utils._rebuild_tensor_v2" || g == "torch._utils._rebuild_tensor") {
      const auto& a = args->items;
      bool ok1 = false, ok2 = false;
      GXL_CHECK(a.size() >= 4 && a[0]->kind == PyVal::Storage && a[1]->kind == PyVal::Int, file_, ": data.pkl: ", g,
                " with unexpected arguments at byte ", at, near());
      auto v = make(PyVal::Tensor);
      v->tensor.dtype = a[0]->dtype;
      v->tensor.storage = a[0]->s;
      v->tensor.offset = a[1]->i;
      v->tensor.shape = ints(a[2], ok1);
      v->tensor.stride = ints(a[3], ok2);
      GXL_CHECK(ok1 && ok2 && v->tensor.shape.size() == v->tensor.stride.size(), file_, ": data.pkl: ", g,
                " with a bad size or stride at byte ", at, near());
      push(v);
    } else if (g == "torch._utils._rebuild_parameter") {
      GXL_CHECK(!args->items.empty() && args->items[0]->kind == PyVal::Tensor, file_,
                ": data.pkl: _rebuild_parameter without a tensor at byte ", at, near());
      push(args->items[0]);
    } else if (g == "collections.OrderedDict" || g == "builtins.dict") {
      GXL_CHECK(args->items.empty(), file_, ": data.pkl: ", g, " with arguments at byte ", at, near());
      push(make(PyVal::Dict));
    } else {
      fail(file_, ": data.pkl: unsupported global ", g, " at byte ", at, near());
    }
  }
  void setitem(size_t at) {
    Py v = pop(at), k = pop(at);
    Py d = pop(at);
    GXL_CHECK(d->kind == PyVal::Dict, file_, ": data.pkl: SETITEM on a non-dict at byte ", at, near());
    d->dict.emplace_back(k, v);
    push(d);
  }
  void setitems(size_t at) {
    std::vector<Py> kv = pop_mark(at);
    GXL_CHECK(!stack_.empty() && stack_.back()->kind == PyVal::Dict && kv.size() % 2 == 0, file_,
              ": data.pkl: SETITEMS on a non-dict at byte ", at, near());
    for (size_t k = 0; k < kv.size(); k += 2) stack_.back()->dict.emplace_back(kv[k], kv[k + 1]);
  }
  void append(size_t at) {
    Py v = pop(at);
    GXL_CHECK(!stack_.empty() && stack_.back()->kind == PyVal::List, file_, ": data.pkl: APPEND on a non-list at byte ",
              at, near());
    stack_.back()->items.push_back(v);
  }
  void appends(size_t at) {
    std::vector<Py> v = pop_mark(at);
    GXL_CHECK(!stack_.empty() && stack_.back()->kind == PyVal::List, file_,
              ": data.pkl: APPENDS on a non-list at byte ", at, near());
    for (auto& e : v) stack_.back()->items.push_back(e);
  }
};

std::string key_str(const Py& k) {
  if (k->kind == PyVal::Str) return k->s;
  if (k->kind == PyVal::Int) return std::to_string(k->i);
  return "";
}

struct Zip {
  zip_t* z = nullptr;
  ~Zip() {
    if (z) zip_discard(z);
  }
};

std::vector<uint8_t> read_entry(const std::string& file, zip_t* z, zip_int64_t idx, const std::string& name) {
  zip_stat_t st;
  zip_stat_init(&st);
  GXL_CHECK(zip_stat_index(z, zip_uint64_t(idx), 0, &st) == 0, file, ": cannot stat archive entry ", name);
  std::vector<uint8_t> out(size_t(st.size));
  zip_file_t* f = zip_fopen_index(z, zip_uint64_t(idx), 0);
  GXL_CHECK(f, file, ": cannot open archive entry ", name, ": ", zip_strerror(z));
  const zip_int64_t n = out.empty() ? 0 : zip_fread(f, out.data(), out.size());
  zip_fclose(f);
  GXL_CHECK(n == zip_int64_t(out.size()), file, ": archive entry ", name, " is truncated");
  return out;
}

uint16_t rd16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }

double f16_to_double(uint16_t h) {
  const int e = (h >> 10) & 31, m = h & 1023;
  const double s = (h & 0x8000) ? -1.0 : 1.0;
  if (e == 0) return s * std::ldexp(double(m), -24);
  if (e == 31) return m ? std::nan("") : s * INFINITY;
  return s * std::ldexp(double(m + 1024), e - 25);
}

double element(const std::string& dt, const uint8_t* p) {
  if (dt == "F32") {
    float v;
    std::memcpy(&v, p, 4);
    return v;
  }
  if (dt == "F64") {
    double v;
    std::memcpy(&v, p, 8);
    return v;
  }
  if (dt == "F16") return f16_to_double(rd16(p));
  if (dt == "BF16") {
    const uint32_t u = uint32_t(rd16(p)) << 16;
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  if (dt == "I64") {
    int64_t v;
    std::memcpy(&v, p, 8);
    return double(v);
  }
  if (dt == "I32") {
    int32_t v;
    std::memcpy(&v, p, 4);
    return v;
  }
  if (dt == "I16") return int16_t(rd16(p));
  if (dt == "I8") return int8_t(p[0]);
  return p[0];  // U8, BOOL
}

}  // namespace

TorchCheckpoint TorchCheckpoint::open(const std::string& path) {
  TorchCheckpoint ck;
  ck.path_ = path;
  int err = 0;
  Zip zip;
  zip.z = zip_open(path.c_str(), ZIP_RDONLY, &err);
  if (!zip.z) {
    zip_error_t ze;
    zip_error_init_with_code(&ze, err);
    const std::string msg = zip_error_strerror(&ze);
    zip_error_fini(&ze);
    fail(path, ": not a PyTorch zip checkpoint (", msg,
         "); legacy pre-1.6 torch.save files are not supported, re-save with a current PyTorch");
  }
  // Entries: <archive>/data.pkl and <archive>/data/<key>.
  const zip_int64_t n = zip_get_num_entries(zip.z, 0);
  std::string prefix;
  zip_int64_t pkl = -1;
  for (zip_int64_t i = 0; i < n; ++i) {
    const std::string name = zip_get_name(zip.z, zip_uint64_t(i), 0);
    const size_t slash = name.find('/');
    if (slash != std::string::npos && name.substr(slash + 1) == "data.pkl") {
      prefix = name.substr(0, slash + 1);
      pkl = i;
    }
  }
  GXL_CHECK(pkl >= 0, path, ": zip archive without <archive>/data.pkl: not a torch.save checkpoint");
  const std::vector<uint8_t> bytes = read_entry(path, zip.z, pkl, prefix + "data.pkl");
  Py root = Unpickler(path, bytes).run();

  // Flatten to dotted names.
  std::vector<std::pair<std::string, Py>> leaves;
  std::function<void(const std::string&, const Py&)> walk = [&](const std::string& name, const Py& v) {
    const std::string pre = name.empty() ? "" : name + ".";
    if (v->kind == PyVal::Dict) {
      for (auto& [k, x] : v->dict) {
        const std::string ks = key_str(k);
        if (!ks.empty()) walk(pre + ks, x);
      }
    } else if (v->kind == PyVal::List || v->kind == PyVal::Tuple) {
      for (size_t i = 0; i < v->items.size(); ++i) walk(pre + std::to_string(i), v->items[i]);
    } else {
      leaves.emplace_back(name, v);
    }
  };
  walk("", root);

  for (auto& [name, v] : leaves) {
    if (v->kind == PyVal::Int || v->kind == PyVal::Bool) ck.scalars_[name] = double(v->i);
    if (v->kind == PyVal::Float) ck.scalars_[name] = v->f;
    if (v->kind != PyVal::Tensor) continue;
    const TorchTensorInfo& t = v->tensor;
    GXL_CHECK(!ck.tensors_.count(name), path, ": tensor ", name, " appears twice");
    if (!ck.storages_.count(t.storage)) {
      const std::string entry = prefix + "data/" + t.storage;
      const zip_int64_t idx = zip_name_locate(zip.z, entry.c_str(), 0);
      GXL_CHECK(idx >= 0, path, ": tensor ", name, ": storage ", entry, " is missing from the archive");
      ck.storages_[t.storage] = read_entry(path, zip.z, idx, entry);
      ck.storage_dtype_[t.storage] = t.dtype;
    }
    GXL_CHECK(ck.storage_dtype_[t.storage] == t.dtype, path, ": tensor ", name, ": storage ", t.storage,
              " is used with two dtypes");
    const int64_t es = torch_dtype_size(t.dtype);
    const int64_t avail = int64_t(ck.storages_[t.storage].size()) / es;
    // Every element index offset + sum (i_k * stride_k) must lie in [0, avail).
    int64_t lo = t.offset, hi = t.offset;
    bool empty = false;
    for (size_t d = 0; d < t.shape.size(); ++d) {
      GXL_CHECK(t.shape[d] >= 0, path, ": tensor ", name, ": negative size");
      if (t.shape[d] == 0) empty = true;
      const int64_t span = (t.shape[d] - 1) * t.stride[d];
      (span < 0 ? lo : hi) += span;
    }
    GXL_CHECK(empty || (lo >= 0 && hi < avail), path, ": tensor ", name, " reaches elements [", lo, ", ", hi,
              "] of storage ", t.storage, ", which holds ", avail, " ", t.dtype, " elements");
    ck.tensors_[name] = t;
    ck.names_.push_back(name);
  }
  return ck;
}

const TorchTensorInfo& TorchCheckpoint::tensor(const std::string& name) const {
  auto it = tensors_.find(name);
  GXL_CHECK(it != tensors_.end(), path_, ": no tensor '", name, "'");
  return it->second;
}

double TorchCheckpoint::scalar(const std::string& name) const {
  auto it = scalars_.find(name);
  GXL_CHECK(it != scalars_.end(), path_, ": no scalar '", name, "'");
  return it->second;
}

std::vector<double> TorchCheckpoint::read_f64(const std::string& name) const {
  const TorchTensorInfo& t = tensor(name);
  const std::vector<uint8_t>& s = storages_.at(t.storage);
  const int64_t es = torch_dtype_size(t.dtype), N = t.numel(), nd = int64_t(t.shape.size());
  std::vector<double> out(size_t(std::max<int64_t>(N, 0)));
  std::vector<int64_t> idx(size_t(nd), 0);
  for (int64_t i = 0; i < N; ++i) {  // row-major walk with strides
    int64_t e = t.offset;
    for (int64_t d = 0; d < nd; ++d) e += idx[size_t(d)] * t.stride[size_t(d)];
    out[size_t(i)] = element(t.dtype, s.data() + e * es);
    for (int64_t d = nd - 1; d >= 0; --d) {
      if (++idx[size_t(d)] < t.shape[size_t(d)]) break;
      idx[size_t(d)] = 0;
    }
  }
  return out;
}

std::vector<float> TorchCheckpoint::read_f32(const std::string& name) const {
  const std::vector<double> d = read_f64(name);
  return std::vector<float>(d.begin(), d.end());
}

}  // namespace gxl

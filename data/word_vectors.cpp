#include "data/word_vectors.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace gxl {
namespace {

constexpr int32_t kFastTextMagic = 793712314;
constexpr int64_t kMaxDim = 100000;  // no real embedding is wider; bounds what a header can make us allocate

std::string lower(std::string s) {
  for (auto& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Read-only mapping of a whole file; released on destruction.
class Mapped {
 public:
  explicit Mapped(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_RDONLY);
    GXL_CHECK(fd_ >= 0, "word vectors: cannot open '", path, "'");
    struct stat st {};
    ::fstat(fd_, &st);
    size_ = size_t(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
      GXL_CHECK(p != MAP_FAILED, "word vectors: cannot map '", path, "'");
      data_ = static_cast<const uint8_t*>(p);
    }
  }
  ~Mapped() {
    if (data_) ::munmap(const_cast<uint8_t*>(data_), size_);
    if (fd_ >= 0) ::close(fd_);
  }
  Mapped(const Mapped&) = delete;
  Mapped& operator=(const Mapped&) = delete;
  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }

 private:
  std::string path_;
  int fd_ = -1;
  size_t size_ = 0;
  const uint8_t* data_ = nullptr;
};

// Little-endian cursor over the mapping; every read checks bounds and names the field.
struct Cursor {
  const Mapped& m;
  const std::string& path;
  size_t pos = 0;
  void need(size_t n, const char* field) const {
    GXL_CHECK(n <= m.size() - pos, "word vectors: '", path, "': truncated at byte ", pos, " reading ", field);
  }
  template <class T>
  T get(const char* field) {
    need(sizeof(T), field);
    T v;
    std::memcpy(&v, m.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  size_t left() const { return m.size() - pos; }
  const uint8_t* take(size_t n, const char* field) {
    need(n, field);
    const uint8_t* p = m.data() + pos;
    pos += n;
    return p;
  }
};

struct PQ {
  int32_t dim = 0, nsubq = 0, dsub = 0, lastdsub = 0;
  const uint8_t* centroids = nullptr;  // [dim * 256] float32, possibly unaligned in the file
  void load(Cursor& c) {
    dim = c.get<int32_t>("pq dim");
    nsubq = c.get<int32_t>("pq nsubq");
    dsub = c.get<int32_t>("pq dsub");
    lastdsub = c.get<int32_t>("pq lastdsub");
    // In 64 bits: two int32 fields multiplied can overflow int (found by fuzz_word_vectors).
    GXL_CHECK(dim > 0 && nsubq > 0 && dsub > 0 && lastdsub > 0 &&
                  int64_t(nsubq - 1) * int64_t(dsub) + int64_t(lastdsub) == int64_t(dim),
              "word vectors: '", c.path, "': inconsistent product quantizer (dim ", dim, ", nsubq ", nsubq, ", dsub ",
              dsub, ", lastdsub ", lastdsub, ")");
    GXL_CHECK(dim <= kMaxDim, "word vectors: '", c.path, "': field 'pq dim' is ", dim, ", expected 1..", kMaxDim);
    centroids = c.take(size_t(dim) * 256 * 4, "pq centroids");
  }
  // Byte address of centroid `code` of sub-quantizer m (read it with memcpy: the file need not align it).
  const uint8_t* centroid(int m, uint8_t code) const {
    return centroids +
           4 * (m == nsubq - 1 ? size_t(m) * 256 * dsub + size_t(code) * lastdsub : (size_t(m) * 256 + code) * dsub);
  }
};

class FastTextBin final : public WordVectors {
 public:
  explicit FastTextBin(const std::string& path) : path_(path), map_(path) {
    Cursor c{map_, path_};
    GXL_CHECK(c.get<int32_t>("magic") == kFastTextMagic, "word vectors: '", path, "': not a fastText binary");
    const int32_t version = c.get<int32_t>("version");
    GXL_CHECK(version == 11 || version == 12, "word vectors: '", path, "': field 'version' is ", version,
              ", expected 11 or 12");
    dim_ = c.get<int32_t>("dim");
    for (const char* f : {"ws", "epoch", "minCount", "neg", "wordNgrams", "loss"}) c.get<int32_t>(f);
    const int32_t model = c.get<int32_t>("model");
    bucket_ = c.get<int32_t>("bucket");
    minn_ = c.get<int32_t>("minn");
    maxn_ = c.get<int32_t>("maxn");
    c.get<int32_t>("lrUpdateRate");
    c.get<double>("t");
    if (version == 11 && model == 3) maxn_ = 0;  // old supervised models had no char n-grams
    GXL_CHECK(dim_ > 0 && dim_ < kMaxDim, "word vectors: '", path, "': field 'dim' is ", dim_);
    GXL_CHECK(bucket_ >= 0 && minn_ >= 0 && maxn_ >= 0, "word vectors: '", path, "': negative bucket/minn/maxn");

    const int32_t size = c.get<int32_t>("dict size");
    nwords_ = c.get<int32_t>("dict nwords");
    c.get<int32_t>("dict nlabels");
    c.get<int64_t>("dict ntokens");
    const int64_t prune = c.get<int64_t>("dict pruneidx_size");
    GXL_CHECK(size >= 0 && nwords_ >= 0 && nwords_ <= size, "word vectors: '", path, "': bad dictionary sizes ", size,
              "/", nwords_);
    // An entry is at least a NUL, an int64 count and a type byte.
    GXL_CHECK(size_t(size) <= c.left() / 10, "word vectors: '", path, "': field 'dict size' is ", size, " but only ",
              c.left(), " bytes follow (truncated file?)");
    words_.reserve(size);
    index_.reserve(size_t(size) * 2);
    for (int32_t i = 0; i < size; ++i) {
      const uint8_t* start = map_.data() + c.pos;
      const void* z = std::memchr(start, 0, map_.size() - c.pos);
      GXL_CHECK(z, "word vectors: '", path, "': truncated in dictionary entry ", i);
      std::string w(reinterpret_cast<const char*>(start), static_cast<const uint8_t*>(z) - start);
      c.pos += w.size() + 1;
      c.get<int64_t>("entry count");
      c.get<int8_t>("entry type");
      index_.emplace(w, i);
      words_.push_back(std::move(w));
    }
    pruned_ = prune;
    for (int64_t i = 0; i < prune; ++i) {
      const int32_t from = c.get<int32_t>("pruneidx from"), to = c.get<int32_t>("pruneidx to");
      pruneidx_[from] = to;
    }
    quant_ = c.get<uint8_t>("quant_input") != 0;
    if (!quant_) {
      rows_ = c.get<int64_t>("input rows");
      const int64_t n = c.get<int64_t>("input cols");
      GXL_CHECK(n == dim_, "word vectors: '", path, "': input matrix has ", n, " columns, dim is ", dim_);
      GXL_CHECK(rows_ >= 0 && uint64_t(rows_) <= c.left() / (size_t(n) * 4), "word vectors: '", path,
                "': field 'input rows' is ", rows_, " but only ", c.left(), " bytes follow (truncated file?)");
      dense_ = c.take(size_t(rows_) * size_t(n) * 4, "input matrix");
    } else {
      qnorm_ = c.get<uint8_t>("qnorm") != 0;
      rows_ = c.get<int64_t>("input rows");
      const int64_t n = c.get<int64_t>("input cols");
      GXL_CHECK(n == dim_, "word vectors: '", path, "': quantized matrix has ", n, " columns, dim is ", dim_);
      GXL_CHECK(rows_ >= 0 && rows_ <= INT32_MAX, "word vectors: '", path, "': field 'input rows' is ", rows_);
      const int32_t codesize = c.get<int32_t>("codesize");
      GXL_CHECK(codesize >= 0, "word vectors: '", path, "': field 'codesize' is ", codesize);
      codes_ = c.take(size_t(codesize), "codes");
      pq_.load(c);
      GXL_CHECK(pq_.dim == dim_, "word vectors: '", path, "': field 'pq dim' is ", pq_.dim, ", dim is ", dim_);
      // Both factors fit in 31 bits, so the product cannot wrap in 64.
      GXL_CHECK(int64_t(codesize) == rows_ * int64_t(pq_.nsubq), "word vectors: '", path, "': codesize ", codesize,
                " != rows x nsubq");
      if (qnorm_) {
        norm_codes_ = c.take(size_t(rows_), "norm codes");
        npq_.load(c);
      }
    }
    GXL_CHECK(rows_ >= nwords_, "word vectors: '", path, "': input matrix has fewer rows than words");
    if (bucket_ == 0) maxn_ = 0;  // no n-gram buckets: nothing to hash into (fastText itself skips them)
  }

  int dim() const override { return dim_; }
  std::string format() const override { return quant_ ? "fasttext-ftz" : "fasttext-bin"; }
  bool has_subwords() const override { return maxn_ > 0; }

  std::vector<float> vector(const std::string& word) const override {
    std::vector<int64_t> ids;
    auto it = index_.find(word);
    if (it != index_.end()) ids.push_back(it->second);
    if (word != "</s>") subwords("<" + word + ">", ids);
    // Same float operations in the same order as fastText: row sums, then *= float(1.0 / n).
    std::vector<float> v(dim_, 0.f);
    for (int64_t id : ids) add_row(v, id);
    if (!ids.empty()) {
      const float s = float(1.0 / double(ids.size()));
      for (auto& x : v) x *= s;
    }
    return v;
  }

 private:
  void subwords(const std::string& w, std::vector<int64_t>& ids) const {
    for (size_t i = 0; i < w.size(); ++i) {
      if ((w[i] & 0xC0) == 0x80) continue;
      std::string ng;
      for (size_t j = i, n = 1; j < w.size() && n <= size_t(maxn_); ++n) {
        ng.push_back(w[j++]);
        while (j < w.size() && (w[j] & 0xC0) == 0x80) ng.push_back(w[j++]);
        if (n >= size_t(minn_) && !(n == 1 && (i == 0 || j == w.size()))) {
          int32_t h = int32_t(fasttext_hash(ng) % uint32_t(bucket_));
          if (pruned_ == 0) continue;
          if (pruned_ > 0) {
            auto p = pruneidx_.find(h);
            if (p == pruneidx_.end()) continue;
            h = p->second;
          }
          ids.push_back(int64_t(nwords_) + h);
        }
      }
    }
  }

  // Rows sit at arbitrary byte offsets in real files: copy them out with memcpy, never dereference a float*.
  void add_row(std::vector<float>& v, int64_t id) const {
    GXL_CHECK(id >= 0 && id < rows_, "word vectors: '", path_, "': row ", id, " outside the input matrix");
    std::vector<float> r(static_cast<size_t>(dim_));
    if (!quant_) {
      std::memcpy(r.data(), dense_ + size_t(id) * dim_ * 4, size_t(dim_) * 4);
      for (int j = 0; j < dim_; ++j) v[j] += r[j];
      return;
    }
    float norm = 1.f;
    if (qnorm_) std::memcpy(&norm, npq_.centroid(0, norm_codes_[id]), 4);
    const uint8_t* code = codes_ + size_t(pq_.nsubq) * id;
    for (int m = 0; m < pq_.nsubq; ++m) {
      const int d = m == pq_.nsubq - 1 ? pq_.lastdsub : pq_.dsub;
      std::memcpy(r.data(), pq_.centroid(m, code[m]), size_t(d) * 4);
      for (int n = 0; n < d; ++n) v[m * pq_.dsub + n] += norm * r[n];
    }
  }

  std::string path_;
  Mapped map_;
  int32_t dim_ = 0, bucket_ = 0, minn_ = 0, maxn_ = 0, nwords_ = 0;
  int64_t pruned_ = -1, rows_ = 0;
  std::vector<std::string> words_;
  std::unordered_map<std::string, int32_t> index_;
  std::unordered_map<int32_t, int32_t> pruneidx_;
  bool quant_ = false, qnorm_ = false;
  const uint8_t* dense_ = nullptr;  // [rows, dim] float32
  const uint8_t* codes_ = nullptr;
  const uint8_t* norm_codes_ = nullptr;
  PQ pq_, npq_;
};

class TableVectors final : public WordVectors {
 public:
  TableVectors(std::string fmt, int dim) : fmt_(std::move(fmt)), dim_(dim) {}
  int dim() const override { return dim_; }
  std::string format() const override { return fmt_; }
  bool has_subwords() const override { return false; }
  std::vector<float> vector(const std::string& word) const override {
    auto it = table_.find(word);
    if (it == table_.end()) it = table_.find(lower(word));
    if (it == table_.end()) return std::vector<float>(dim_, 0.f);
    return std::vector<float>(data_.begin() + it->second * dim_, data_.begin() + (it->second + 1) * dim_);
  }
  void add(const std::string& w, const float* v) {
    if (table_.count(w)) return;  // first occurrence wins, as in gensim
    table_.emplace(w, table_.size());
    data_.insert(data_.end(), v, v + dim_);
  }

 private:
  std::string fmt_;
  int dim_;
  std::unordered_map<std::string, size_t> table_;
  std::vector<float> data_;
};

bool wanted(const std::unordered_set<std::string>* only, const std::string& w) {
  return !only || only->count(w) || only->count(lower(w));
}

std::unique_ptr<WordVectors> load_text(const std::string& path, const std::unordered_set<std::string>* only) {
  std::ifstream in(path);
  GXL_CHECK(in, "word vectors: cannot open '", path, "'");
  std::string line;
  int lineno = 1;
  GXL_CHECK(std::getline(in, line), "word vectors: '", path, "' is empty");
  std::vector<std::string> first;
  {
    std::istringstream is(line);
    std::string t;
    while (is >> t) first.push_back(t);
  }
  auto is_int = [](const std::string& s) {
    return !s.empty() &&
           std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  };
  const bool header = first.size() == 2 && is_int(first[0]) && is_int(first[1]);
  if (header)
    GXL_CHECK(first[1].size() <= 6 && std::stol(first[1]) <= kMaxDim, "word vectors: '", path,
              "':1: header dimension is ", first[1], ", expected 1..", kMaxDim);
  const int dim = header ? int(std::stol(first[1])) : int(first.size()) - 1;
  GXL_CHECK(dim > 0, "word vectors: '", path, "':1: cannot tell the vector dimension");
  GXL_CHECK(dim <= kMaxDim, "word vectors: '", path, "':1: ", dim, " numbers on the first line, at most ", kMaxDim);
  auto t = std::make_unique<TableVectors>(header ? "vec" : "glove", dim);
  std::vector<float> v(dim);
  auto parse = [&](const std::string& l) {
    std::istringstream is(l);
    std::string w;
    if (!(is >> w)) return;  // blank line
    for (int j = 0; j < dim; ++j)
      GXL_CHECK(is >> v[j], "word vectors: '", path, "':", lineno, ": expected ", dim, " numbers after '", w, "'");
    std::string extra;
    GXL_CHECK(!(is >> extra), "word vectors: '", path, "':", lineno, ": more than ", dim, " numbers");
    if (wanted(only, w)) t->add(w, v.data());
  };
  if (!header) parse(line);
  while (std::getline(in, line)) {
    ++lineno;
    parse(line);
  }
  return t;
}

std::unique_ptr<WordVectors> load_word2vec_bin(const std::string& path, const std::unordered_set<std::string>* only) {
  Mapped m(path);
  const char* p = reinterpret_cast<const char*>(m.data());
  const char* end = p + m.size();
  const char* nl = static_cast<const char*>(std::memchr(p, '\n', m.size()));
  GXL_CHECK(nl, "word vectors: '", path, "': no header line");
  long long n = 0, dim = 0;
  GXL_CHECK(std::sscanf(std::string(p, nl).c_str(), "%lld %lld", &n, &dim) == 2 && n >= 0 && dim > 0, "word vectors: '",
            path, "':1: header must be '<count> <dim>'");
  GXL_CHECK(dim <= kMaxDim, "word vectors: '", path, "':1: header dimension is ", dim, ", expected 1..", kMaxDim);
  auto t = std::make_unique<TableVectors>("word2vec-bin", int(dim));
  p = nl + 1;
  for (long long i = 0; i < n; ++i) {
    while (p < end && (*p == '\n' || *p == ' ')) ++p;
    const char* sp = p;
    while (sp < end && *sp != ' ') ++sp;
    GXL_CHECK(sp < end && end - sp - 1 >= dim * 4, "word vectors: '", path, "': truncated at row ", i + 1, " of ", n);
    std::string w(p, sp);
    std::vector<float> v(dim);
    std::memcpy(v.data(), sp + 1, dim * 4);
    if (wanted(only, w)) t->add(w, v.data());
    p = sp + 1 + dim * 4;
  }
  return t;
}

}  // namespace

uint32_t fasttext_hash(const std::string& s) {
  uint32_t h = 2166136261u;
  for (char c : s) {
    h ^= uint32_t(int8_t(c));
    h *= 16777619u;
  }
  return h;
}

std::unique_ptr<WordVectors> WordVectors::load(const std::string& path, const std::unordered_set<std::string>* only) {
  std::ifstream in(path, std::ios::binary);
  GXL_CHECK(in, "word vectors: cannot open '", path, "'");
  char head[4096] = {};
  in.read(head, sizeof head);
  const size_t got = size_t(in.gcount());
  int32_t magic = 0;
  if (got >= 4) std::memcpy(&magic, head, 4);
  if (magic == kFastTextMagic) return std::make_unique<FastTextBin>(path);
  // word2vec binary: a text header line followed by raw float bytes.
  const char* nl = static_cast<const char*>(std::memchr(head, '\n', got));
  bool binary = false;
  if (nl)
    for (const char* q = nl + 1; q < head + got; ++q)
      if (*q == '\0' || (uint8_t(*q) < 0x20 && *q != '\n' && *q != '\t' && *q != '\r')) binary = true;
  return binary ? load_word2vec_bin(path, only) : load_text(path, only);
}

std::vector<float> text_features(const std::vector<Word>& words, int64_t frames, const WordVectors& wv, int fps) {
  const int d = wv.dim();
  std::vector<float> out(size_t(frames) * d, 0.f);
  const std::vector<int> at = align_words(words, frames, fps);
  std::unordered_map<std::string, std::vector<float>> memo;
  for (int64_t k = 0; k < frames; ++k) {
    if (at[k] < 0) continue;
    const std::string& w = words[at[k]].text;
    auto it = memo.find(w);
    if (it == memo.end()) it = memo.emplace(w, wv.vector(w)).first;
    std::copy(it->second.begin(), it->second.end(), out.begin() + k * d);
  }
  return out;
}

}  // namespace gxl

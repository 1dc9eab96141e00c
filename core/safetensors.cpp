#include "core/safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/utf8.h"

namespace gxl {

static_assert(std::endian::native == std::endian::little, "safetensors data is little-endian; so is this code");

namespace {

// The reference implementation refuses headers above 100 MB; so do we (a corrupt length must not
// make us allocate gigabytes).
constexpr uint64_t kMaxHeader = 100'000'000;
// Real headers nest 3 levels; a deeper one is hostile, and printing it back would recurse once per level.
constexpr int kMaxDepth = 64;

// Deepest [ / { nesting outside strings (the JSON parser checks everything else).
int json_depth(std::string_view t) {
  int d = 0, worst = 0;
  bool str = false;
  for (size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (str) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        str = false;
    } else if (c == '"') {
      str = true;
    } else if (c == '[' || c == '{') {
      worst = std::max(worst, ++d);
    } else if (c == ']' || c == '}') {
      --d;
    }
  }
  return worst;
}

float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000u) << 16;
  const uint32_t exp = (h >> 10) & 0x1f, man = h & 0x3ffu;
  uint32_t bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (man << 13);  // inf / nan
  } else if (exp != 0) {
    bits = sign | ((exp + 112) << 23) | (man << 13);
  } else if (man == 0) {
    bits = sign;
  } else {
    // Subnormal half: value = man * 2^-24, exact in float.
    float f = float(man) * 0x1p-24f;
    return sign ? -f : f;
  }
  return std::bit_cast<float>(bits);
}

std::string json_kind(const nlohmann::json& j) { return std::string(j.type_name()) + " " + j.dump(); }

}  // namespace

int safetensors_dtype_size(const std::string& d) {
  if (d == "F64" || d == "I64" || d == "U64") return 8;
  if (d == "F32" || d == "I32" || d == "U32") return 4;
  if (d == "F16" || d == "BF16" || d == "I16" || d == "U16") return 2;
  if (d == "I8" || d == "U8" || d == "BOOL" || d == "F8_E5M2" || d == "F8_E4M3") return 1;
  return 0;
}

int64_t SafetensorsEntry::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

SafetensorsFile SafetensorsFile::open(const std::string& path) {
  SafetensorsFile f;
  f.path_ = path;
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  GXL_CHECK(!ec, path, ": cannot open safetensors file (", ec.message(), ")");
  std::ifstream in(path, std::ios::binary);
  GXL_CHECK(in, path, ": cannot open safetensors file");
  GXL_CHECK(file_size >= 8, path, ": file is ", file_size, " bytes, expected at least the 8-byte header length");
  unsigned char lenb[8];
  in.read(reinterpret_cast<char*>(lenb), 8);
  GXL_CHECK(in, path, ": cannot read the header length");
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | lenb[i];
  GXL_CHECK(n <= file_size - 8, path, ": header length ", n, " exceeds the file size ", file_size,
            " (truncated file or not a safetensors file)");
  GXL_CHECK(n <= kMaxHeader, path, ": header length ", n, " exceeds the limit of ", kMaxHeader, " bytes");
  GXL_CHECK(n >= 2, path, ": header length ", n, " is too short for a JSON object");
  std::string text(size_t(n), '\0');
  in.read(text.data(), std::streamsize(n));
  GXL_CHECK(in, path, ": cannot read the ", n, "-byte header");
  GXL_CHECK(text[0] == '{', path, ": header must start with '{', got byte ", int(uint8_t(text[0])));
  f.data_start_ = 8 + n;
  GXL_CHECK(json_depth(text) <= kMaxDepth, path, ": header nests deeper than ", kMaxDepth, " levels");

  // The reference parser rejects duplicate keys; nlohmann would silently keep the last one.
  std::set<std::string> seen;
  std::string dup;
  auto cb = [&](int depth, nlohmann::json::parse_event_t ev, nlohmann::json& parsed) {
    if (ev == nlohmann::json::parse_event_t::key && depth == 1) {
      const std::string k = parsed.get<std::string>();
      if (!seen.insert(k).second && dup.empty()) dup = k;
    }
    return true;
  };
  nlohmann::json h;
  try {
    h = nlohmann::json::parse(text, cb);
  } catch (const std::exception& e) {
    fail(path, ": header is not valid JSON: ", e.what());
  }
  GXL_CHECK(dup.empty(), path, ": duplicate key '", dup, "' in the header");
  GXL_CHECK(h.is_object(), path, ": header must be a JSON object, got ", h.type_name());

  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& name = it.key();
    const nlohmann::json& v = it.value();
    if (name == "__metadata__") {
      if (v.is_null()) continue;
      GXL_CHECK(v.is_object(), path, ": __metadata__ must be an object of strings, got ", v.type_name());
      for (auto m = v.begin(); m != v.end(); ++m) {
        GXL_CHECK(m.value().is_string(), path, ": __metadata__ key '", m.key(), "' must be a string, got ",
                  json_kind(m.value()));
        f.metadata_[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    GXL_CHECK(v.is_object(), path, ": tensor '", name, "': entry must be an object, got ", v.type_name());
    for (auto k = v.begin(); k != v.end(); ++k)
      GXL_CHECK(k.key() == "dtype" || k.key() == "shape" || k.key() == "data_offsets", path, ": tensor '", name,
                "': unknown field '", k.key(), "'");
    SafetensorsEntry e;
    GXL_CHECK(v.contains("dtype"), path, ": tensor '", name, "': missing 'dtype'");
    GXL_CHECK(v["dtype"].is_string(), path, ": tensor '", name, "': dtype must be a string, got ",
              json_kind(v["dtype"]));
    e.dtype = v["dtype"].get<std::string>();
    const int esize = safetensors_dtype_size(e.dtype);
    GXL_CHECK(esize > 0, path, ": tensor '", name, "': unknown dtype '", e.dtype, "'");

    GXL_CHECK(v.contains("shape"), path, ": tensor '", name, "': missing 'shape'");
    const nlohmann::json& s = v["shape"];
    GXL_CHECK(s.is_array(), path, ": tensor '", name, "': shape must be an array, got ", json_kind(s));
    uint64_t numel = 1;
    for (const auto& d : s) {
      GXL_CHECK(d.is_number_unsigned(), path, ": tensor '", name,
                "': shape entries must be non-negative integers, got ", s.dump());
      const uint64_t dim = d.get<uint64_t>();
      GXL_CHECK(dim <= uint64_t(std::numeric_limits<int64_t>::max()) &&
                    (dim == 0 || numel <= uint64_t(std::numeric_limits<int64_t>::max()) / dim),
                path, ": tensor '", name, "': shape ", s.dump(), " overflows");
      numel *= dim;
      e.shape.push_back(int64_t(dim));
    }

    GXL_CHECK(v.contains("data_offsets"), path, ": tensor '", name, "': missing 'data_offsets'");
    const nlohmann::json& o = v["data_offsets"];
    GXL_CHECK(o.is_array() && o.size() == 2 && o[0].is_number_unsigned() && o[1].is_number_unsigned(), path,
              ": tensor '", name, "': data_offsets must be [begin, end] of non-negative integers, got ", o.dump());
    e.begin = o[0].get<uint64_t>();
    e.end = o[1].get<uint64_t>();
    GXL_CHECK(e.begin <= e.end, path, ": tensor '", name, "': data_offsets [", e.begin, ", ", e.end,
              "] has begin after end");
    GXL_CHECK(
        numel <= std::numeric_limits<uint64_t>::max() / uint64_t(esize) && numel * uint64_t(esize) == e.end - e.begin,
        path, ": tensor '", name, "': shape ", s.dump(), " of ", e.dtype, " needs ", numel, " x ", esize,
        " bytes but data_offsets [", e.begin, ", ", e.end, "] span ", e.end - e.begin);
    f.entries_.emplace(name, std::move(e));
  }

  // The tensors must tile the data section exactly: no overlap, no hole, nothing after the last.
  std::vector<std::pair<const std::string*, const SafetensorsEntry*>> order;
  for (const auto& [k, e] : f.entries_) order.push_back({&k, &e});
  std::sort(order.begin(), order.end(), [](const auto& a, const auto& b) {
    return a.second->begin != b.second->begin ? a.second->begin < b.second->begin : a.second->end < b.second->end;
  });
  uint64_t cursor = 0;
  const std::string* prev = nullptr;
  for (const auto& [k, e] : order) {
    GXL_CHECK(e->begin >= cursor, path, ": tensor '", *k, "': data_offsets [", e->begin, ", ", e->end,
              "] overlap tensor '", (prev ? *prev : std::string()), "' (which ends at ", cursor, ")");
    GXL_CHECK(e->begin == cursor, path, ": tensor '", *k, "': data_offsets begin ", e->begin,
              " leaves a hole after byte ", cursor, " of the data section");
    cursor = e->end;
    prev = k;
  }
  const uint64_t data_size = file_size - f.data_start_;
  GXL_CHECK(cursor <= data_size, path, ": truncated file: tensor '", (prev ? *prev : std::string()),
            "' ends at data byte ", cursor, " but the data section holds only ", data_size, " bytes");
  GXL_CHECK(cursor == data_size, path, ": ", data_size - cursor, " bytes after the last tensor (data section is ",
            data_size, " bytes, tensors cover ", cursor, ")");
  return f;
}

const SafetensorsEntry& SafetensorsFile::entry(const std::string& name) const {
  auto it = entries_.find(name);
  GXL_CHECK(it != entries_.end(), path_, ": no tensor '", name, "'");
  return it->second;
}

void SafetensorsFile::read_f32(const std::string& name, float* dst) const {
  const SafetensorsEntry& e = entry(name);
  const std::string& d = e.dtype;
  GXL_CHECK(d == "F32" || d == "F64" || d == "F16" || d == "BF16", path_, ": tensor '", name, "': dtype ", d,
            " cannot be read as float (supported: F32, F64, F16, BF16)");
  const int64_t n = e.numel();
  if (n == 0) return;
  std::ifstream in(path_, std::ios::binary);
  GXL_CHECK(in, path_, ": cannot reopen to read tensor '", name, "'");
  in.seekg(std::streamoff(data_start_ + e.begin));
  const std::streamsize bytes = std::streamsize(e.end - e.begin);
  if (d == "F32") {
    in.read(reinterpret_cast<char*>(dst), bytes);
  } else {
    std::vector<char> raw(size_t(e.end - e.begin));
    in.read(raw.data(), bytes);
    if (in) {
      if (d == "F64") {
        for (int64_t i = 0; i < n; ++i) {
          double x;
          std::memcpy(&x, raw.data() + 8 * i, 8);
          dst[i] = float(x);
        }
      } else {
        for (int64_t i = 0; i < n; ++i) {
          uint16_t x;
          std::memcpy(&x, raw.data() + 2 * i, 2);
          dst[i] = d == "F16" ? half_to_float(x) : std::bit_cast<float>(uint32_t(x) << 16);
        }
      }
    }
  }
  // open() checked the size, so this only fires if the file changed underneath us.
  GXL_CHECK(in, path_, ": tensor '", name, "': read error (file truncated since it was opened?)");
}

std::vector<float> SafetensorsFile::read_f32(const std::string& name) const {
  std::vector<float> out(size_t(entry(name).numel()));
  read_f32(name, out.data());
  return out;
}

void write_safetensors(const std::string& path, const std::vector<SafetensorsTensorRef>& tensors,
                       const std::map<std::string, std::string>& metadata) {
  std::vector<const SafetensorsTensorRef*> order;
  for (const auto& t : tensors) {
    GXL_CHECK(!t.name.empty() && t.name != "__metadata__", "write_safetensors: '", path, "': invalid tensor name '",
              t.name, "'");
    GXL_CHECK(valid_utf8(t.name), "write_safetensors: '", path, "': tensor name '", t.name, "' is not valid UTF-8");
    order.push_back(&t);
  }
  std::sort(order.begin(), order.end(), [](auto a, auto b) { return a->name < b->name; });
  for (size_t i = 1; i < order.size(); ++i)
    GXL_CHECK(order[i]->name != order[i - 1]->name, "write_safetensors: '", path, "': duplicate tensor '",
              order[i]->name, "'");

  nlohmann::json h = nlohmann::json::object();
  uint64_t off = 0;
  std::vector<uint64_t> bytes(order.size());
  for (size_t i = 0; i < order.size(); ++i) {
    const auto& t = *order[i];
    int64_t n = 1;
    for (int64_t s : t.shape) {
      GXL_CHECK(s >= 0, "write_safetensors: '", path, "': tensor '", t.name, "' has a negative dimension");
      n *= s;
    }
    GXL_CHECK(n == 0 || t.data, "write_safetensors: '", path, "': tensor '", t.name, "' has no data");
    bytes[i] = uint64_t(n) * 4;
    h[t.name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {off, off + bytes[i]}}};
    off += bytes[i];
  }
  for (const auto& [k, v] : metadata)
    GXL_CHECK(valid_utf8(k) && valid_utf8(v), "write_safetensors: '", path, "': metadata '", k, "' is not valid UTF-8");
  if (!metadata.empty()) h["__metadata__"] = metadata;
  std::string header = h.dump();
  header.append((8 - header.size() % 8) % 8, ' ');  // keeps the data section 8-byte aligned
  unsigned char lenb[8];
  for (int i = 0; i < 8; ++i) lenb[i] = uint8_t(uint64_t(header.size()) >> (8 * i));

  AtomicFile f(path, "write_safetensors");
  f.write(lenb, 8);
  f.write(header);
  for (size_t i = 0; i < order.size(); ++i)
    if (bytes[i]) f.write(order[i]->data, size_t(bytes[i]));
  f.commit();
}

}  // namespace gxl

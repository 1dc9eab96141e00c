#include "data/npy.h"

#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace gxl {
namespace {

// Value text of key 'name' in the header dict, e.g. "'<f4'" or "(3, 4)"; empty when absent.
std::string dict_value(const std::string& hdr, const std::string& key) {
  auto k = hdr.find("'" + key + "'");
  if (k == std::string::npos) k = hdr.find("\"" + key + "\"");
  if (k == std::string::npos) return {};
  auto colon = hdr.find(':', k);
  if (colon == std::string::npos) return {};
  size_t b = colon + 1;
  while (b < hdr.size() && hdr[b] == ' ') ++b;
  size_t e = b;
  if (b < hdr.size() && hdr[b] == '(') {
    e = hdr.find(')', b);
    if (e == std::string::npos) return {};
    return hdr.substr(b, e - b + 1);
  }
  if (b < hdr.size() && (hdr[b] == '\'' || hdr[b] == '"')) {
    e = hdr.find(hdr[b], b + 1);
    if (e == std::string::npos) return {};
    return hdr.substr(b + 1, e - b - 1);
  }
  while (e < hdr.size() && hdr[e] != ',' && hdr[e] != '}') ++e;
  std::string v = hdr.substr(b, e - b);
  while (!v.empty() && v.back() == ' ') v.pop_back();
  return v;
}

}  // namespace

NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  GXL_CHECK(in, "read_npy: cannot open '", path, "'");
  char magic[8];
  in.read(magic, 8);
  GXL_CHECK(in && std::memcmp(magic, "\x93NUMPY", 6) == 0, "read_npy: '", path, "' is not a .npy file (bad magic)");
  const int major = static_cast<unsigned char>(magic[6]);
  uint32_t hlen = 0;
  if (major == 1) {
    unsigned char b[2];
    in.read(reinterpret_cast<char*>(b), 2);
    hlen = b[0] | (b[1] << 8);
  } else if (major == 2 || major == 3) {
    unsigned char b[4];
    in.read(reinterpret_cast<char*>(b), 4);
    hlen = b[0] | (b[1] << 8) | (b[2] << 16) | (uint32_t(b[3]) << 24);
  } else {
    fail("read_npy: '", path, "': unsupported format version ", major, ".", int(magic[7]),
         " (expected 1.0, 2.0 or 3.0)");
  }
  GXL_CHECK(in && hlen < (1u << 24), "read_npy: '", path, "': truncated or oversized header length");
  std::string hdr(hlen, '\0');
  in.read(hdr.data(), hlen);
  GXL_CHECK(in, "read_npy: '", path, "': header truncated (expected ", hlen, " bytes)");

  const std::string descr = dict_value(hdr, "descr");
  const std::string fortran = dict_value(hdr, "fortran_order");
  const std::string shape_s = dict_value(hdr, "shape");
  GXL_CHECK(!descr.empty(), "read_npy: '", path, "': header field 'descr' missing");
  GXL_CHECK(fortran == "False", "read_npy: '", path, "': field 'fortran_order' is '", fortran,
            "', only C order (False) is supported");
  GXL_CHECK(descr == "<f4" || descr == "<f8", "read_npy: '", path, "': field 'descr' is '", descr,
            "', expected '<f4' or '<f8'");
  GXL_CHECK(shape_s.size() >= 2 && shape_s.front() == '(', "read_npy: '", path,
            "': field 'shape' missing or malformed");

  NpyArray a;
  int64_t count = 1;
  std::string inner = shape_s.substr(1, shape_s.size() - 2);
  size_t p = 0;
  while (p < inner.size()) {
    while (p < inner.size() && (inner[p] == ' ' || inner[p] == ',')) ++p;
    if (p >= inner.size()) break;
    size_t q = p;
    while (q < inner.size() && inner[q] >= '0' && inner[q] <= '9') ++q;
    GXL_CHECK(q > p, "read_npy: '", path, "': field 'shape' has a non-integer entry: ", shape_s);
    GXL_CHECK(q - p <= 15, "read_npy: '", path, "': field 'shape' entry ", inner.substr(p, q - p),
              " is too large: ", shape_s);
    int64_t d = std::stoll(inner.substr(p, q - p));
    a.shape.push_back(d);
    GXL_CHECK(d == 0 || count <= (int64_t(1) << 40) / d, "read_npy: '", path, "': field 'shape' too large: ", shape_s);
    count *= d;
    p = q;
  }

  const size_t esize = descr == "<f4" ? 4 : 8;
  in.seekg(0, std::ios::end);
  const int64_t avail = static_cast<int64_t>(in.tellg()) - static_cast<int64_t>((major == 1 ? 10 : 12) + hlen);
  GXL_CHECK(avail >= count * static_cast<int64_t>(esize), "read_npy: '", path, "': data truncated: shape ", shape_s,
            " needs ", count * esize, " bytes, file has ", avail);
  in.seekg((major == 1 ? 10 : 12) + hlen);
  a.data.resize(count);
  if (esize == 4) {
    in.read(reinterpret_cast<char*>(a.data.data()), count * 4);
  } else {
    std::vector<double> tmp(count);
    in.read(reinterpret_cast<char*>(tmp.data()), count * 8);
    for (int64_t i = 0; i < count; ++i) a.data[i] = static_cast<float>(tmp[i]);
  }
  GXL_CHECK(in, "read_npy: '", path, "': read error in data");
  return a;
}

void write_npy(const std::string& path, const std::vector<int64_t>& shape, const float* data) {
  std::string sh = "(";
  int64_t count = 1;
  for (size_t i = 0; i < shape.size(); ++i) {
    GXL_CHECK(shape[i] >= 0, "write_npy: '", path, "': negative dimension ", shape[i]);
    sh += std::to_string(shape[i]);
    if (shape.size() == 1 || i + 1 < shape.size()) sh += ",";
    if (i + 1 < shape.size()) sh += " ";
    count *= shape[i];
  }
  sh += ")";
  std::string hdr = "{'descr': '<f4', 'fortran_order': False, 'shape': " + sh + ", }";
  // Total header (magic 10 bytes + dict + '\n') padded with spaces to a multiple of 64.
  size_t total = 10 + hdr.size() + 1;
  hdr.append((64 - total % 64) % 64, ' ');
  hdr.push_back('\n');
  GXL_CHECK(hdr.size() < 65536, "write_npy: '", path, "': header too long for v1.0");

  AtomicFile out(path, "write_npy");
  out.write("\x93NUMPY\x01\x00", 8);
  const unsigned char hl[2] = {static_cast<unsigned char>(hdr.size() & 0xff),
                               static_cast<unsigned char>(hdr.size() >> 8)};
  out.write(hl, 2);
  out.write(hdr);
  if (count > 0) out.write(data, count * 4);
  out.commit();
}

}  // namespace gxl

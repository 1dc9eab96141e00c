#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "data/npy.h"

namespace fs = std::filesystem;
using gxl::NpyArray;

namespace {
fs::path tmpdir() {
  fs::path d = fs::temp_directory_path() / ("gxl_test_npy_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// Builds a .npy by hand so the reader is checked against the format, not against write_npy.
void raw_npy(const fs::path& p, int major, const std::string& dict, const void* data, size_t bytes) {
  std::string hdr = dict;
  size_t pre = major == 1 ? 10 : 12;
  size_t total = pre + hdr.size() + 1;
  hdr.append((64 - total % 64) % 64, ' ');
  hdr.push_back('\n');
  std::ofstream o(p, std::ios::binary);
  o.write("\x93NUMPY", 6);
  o.put(char(major));
  o.put(0);
  uint32_t n = hdr.size();
  if (major == 1) {
    o.put(char(n & 0xff));
    o.put(char(n >> 8));
  } else
    for (int i = 0; i < 4; ++i) o.put(char((n >> (8 * i)) & 0xff));
  o.write(hdr.data(), hdr.size());
  o.write(static_cast<const char*>(data), bytes);
}
}  // namespace

TEST_CASE("npy: write then read round trip keeps shape and values, header aligned to 64", "[npy]") {
  auto d = tmpdir();
  std::vector<float> v(12);
  for (int i = 0; i < 12; ++i) v[i] = 0.5f * i - 3.25f;
  auto p = (d / "a.npy").string();
  gxl::write_npy(p, {3, 4}, v.data());
  CHECK_FALSE(fs::exists(p + ".tmp"));
  CHECK((fs::file_size(p) - 48) % 64 == 0);  // header padded so data starts 64-aligned
  NpyArray a = gxl::read_npy(p);
  CHECK(a.shape == std::vector<int64_t>{3, 4});
  CHECK(a.data == v);

  gxl::write_npy(p, {5}, v.data());
  a = gxl::read_npy(p);
  CHECK(a.shape == std::vector<int64_t>{5});
  CHECK(a.data[4] == v[4]);

  gxl::write_npy(p, {0, 7}, nullptr);
  a = gxl::read_npy(p);
  CHECK(a.shape == std::vector<int64_t>{0, 7});
  CHECK(a.data.empty());
  fs::remove_all(d);
}

TEST_CASE("npy: reads v2.0 and v3.0 headers and converts <f8", "[npy]") {
  auto d = tmpdir();
  float f[3] = {1.f, -2.f, 3.5f};
  raw_npy(d / "v2.npy", 2, "{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }", f, 12);
  raw_npy(d / "v3.npy", 3, "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3), }", f, 12);
  double g[2] = {0.1, -1e10};
  raw_npy(d / "f8.npy", 1, "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }", g, 16);
  auto a = gxl::read_npy((d / "v2.npy").string());
  CHECK(a.shape == std::vector<int64_t>{3});
  CHECK(a.data == std::vector<float>{1.f, -2.f, 3.5f});
  a = gxl::read_npy((d / "v3.npy").string());
  CHECK(a.shape == std::vector<int64_t>{1, 3});
  a = gxl::read_npy((d / "f8.npy").string());
  CHECK(a.data[0] == 0.1f);
  CHECK(a.data[1] == -1e10f);
  fs::remove_all(d);
}

TEST_CASE("npy: unsupported or damaged files give errors naming the file and field", "[npy]") {
  auto d = tmpdir();
  float f[4] = {};
  auto msg = [](const fs::path& p) {
    try {
      gxl::read_npy(p.string());
    } catch (const gxl::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  raw_npy(d / "fo.npy", 1, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", f, 16);
  CHECK_THAT(msg(d / "fo.npy"), Catch::Contains("fortran_order") && Catch::Contains("fo.npy"));
  raw_npy(d / "i4.npy", 1, "{'descr': '<i4', 'fortran_order': False, 'shape': (4,), }", f, 16);
  CHECK_THAT(msg(d / "i4.npy"), Catch::Contains("descr") && Catch::Contains("<i4"));
  raw_npy(d / "be.npy", 1, "{'descr': '>f4', 'fortran_order': False, 'shape': (4,), }", f, 16);
  CHECK_THAT(msg(d / "be.npy"), Catch::Contains("descr"));
  raw_npy(d / "tr.npy", 1, "{'descr': '<f4', 'fortran_order': False, 'shape': (4, 4), }", f, 16);
  CHECK_THAT(msg(d / "tr.npy"), Catch::Contains("truncated") && Catch::Contains("tr.npy"));
  raw_npy(d / "v9.npy", 9, "{}", f, 0);
  CHECK_THAT(msg(d / "v9.npy"), Catch::Contains("version"));
  {
    std::ofstream o(d / "junk.npy");
    o << "hello world, not numpy";
  }
  CHECK_THAT(msg(d / "junk.npy"), Catch::Contains("magic"));
  CHECK_THAT(msg(d / "missing.npy"), Catch::Contains("cannot open"));
  fs::remove_all(d);
}

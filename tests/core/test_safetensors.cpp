#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/safetensors.h"

using namespace gxl;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

fs::path fresh_dir(const std::string& tag) {
  std::random_device rd;
  fs::path d = fs::temp_directory_path() / ("gxl_st_" + tag + "_" + std::to_string(rd()));
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A file made of the 8-byte length of `header` (or `len_override`), the header, then `data_bytes` zeros.
fs::path raw_file(const fs::path& dir, const std::string& name, const std::string& header, size_t data_bytes,
                  uint64_t len_override = UINT64_MAX) {
  const fs::path p = dir / name;
  std::ofstream out(p, std::ios::binary);
  const uint64_t n = len_override == UINT64_MAX ? header.size() : len_override;
  for (int i = 0; i < 8; ++i) out.put(char(uint8_t(n >> (8 * i))));
  out << header;
  out << std::string(data_bytes, '\0');
  return p;
}

}  // namespace

TEST_CASE("safetensors: write then read round-trips values, shapes, metadata", "[safetensors]") {
  const fs::path dir = fresh_dir("rt");
  const fs::path p = dir / "m.safetensors";
  std::vector<float> a(6), b = {3.5f}, c;
  for (int i = 0; i < 6; ++i) a[size_t(i)] = float(i) * 0.5f - 1.25f;
  a[5] = -std::numeric_limits<float>::infinity();
  // Deliberately unsorted input: the file must hold keys (and data) in sorted order.
  write_safetensors(p.string(), {{"zeta", {2, 3}, a.data()}, {"alpha", {}, b.data()}, {"mid.empty", {0, 4}, c.data()}},
                    {{"k", "v"}, {"gesturexl.config", "{\"x\": 1}"}});
  CHECK_FALSE(fs::exists(dir / "m.safetensors.tmp"));

  const std::string bytes = slurp(p);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | uint8_t(bytes[size_t(i)]);
  CHECK(n % 8 == 0);
  CHECK(bytes.size() == 8 + n + 4 * (6 + 1));
  CHECK(bytes[8] == '{');
  const std::string header = bytes.substr(8, size_t(n));
  // Padding is trailing spaces only.
  CHECK(header.find_last_not_of(' ') == header.rfind('}'));

  SafetensorsFile f = SafetensorsFile::open(p.string());
  REQUIRE(f.entries().size() == 3);
  CHECK(f.metadata().at("k") == "v");
  CHECK(f.metadata().at("gesturexl.config") == "{\"x\": 1}");
  CHECK(f.entry("alpha").shape.empty());
  CHECK(f.entry("alpha").numel() == 1);
  CHECK(f.entry("alpha").begin == 0);
  CHECK(f.entry("mid.empty").begin == 4);
  CHECK(f.entry("mid.empty").end == 4);
  CHECK(f.entry("zeta").shape == std::vector<int64_t>{2, 3});
  CHECK(f.entry("zeta").begin == 4);
  CHECK(f.entry("zeta").dtype == "F32");
  CHECK(f.read_f32("zeta") == a);
  CHECK(f.read_f32("alpha") == b);
  CHECK(f.read_f32("mid.empty").empty());
  CHECK_THROWS_WITH(f.entry("nope"), Contains("m.safetensors") && Contains("'nope'"));
  fs::remove_all(dir);
}

TEST_CASE("safetensors: numpy-written file with F64/F16/BF16 converts exactly, I64 is refused", "[safetensors]") {
  SafetensorsFile f = SafetensorsFile::open(std::string(GXL_TESTDATA) + "/safetensors/dtypes.safetensors");
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> want = {
      0.0f, 1.0f, -2.5f, 0.15625f, 61440.0f, -std::ldexp(1.0f, -15), 3 * std::ldexp(1.0f, -24), inf};
  CHECK(f.entry("f32").shape == std::vector<int64_t>{2, 4});
  CHECK(f.entry("bf16").dtype == "BF16");
  CHECK(f.entry("f16").dtype == "F16");
  CHECK(f.read_f32("f32") == want);
  CHECK(f.read_f32("f64") == want);
  CHECK(f.read_f32("f16") == want);
  CHECK(f.read_f32("bf16") == want);
  CHECK(f.metadata().at("note") == "dtype conversion fixture");
  CHECK_THROWS_WITH(f.read_f32("i64"), Contains("dtypes.safetensors") && Contains("'i64'") && Contains("I64"));
}

TEST_CASE("safetensors: malformed files are errors naming the file and the key", "[safetensors]") {
  const fs::path dir = fresh_dir("bad");
  auto err = [&](const std::string& name, const std::string& header, size_t data, uint64_t len = UINT64_MAX) {
    const fs::path p = raw_file(dir, name, header, data, len);
    try {
      SafetensorsFile::open(p.string());
    } catch (const Error& e) {
      const std::string m = e.what();
      CHECK_THAT(m, Contains(name));
      return m;
    }
    FAIL("no error for " << name);
    return std::string();
  };
  const std::string ok = R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})";
  // The well-formed baseline opens, so each failure below comes from the one thing changed.
  REQUIRE_NOTHROW(SafetensorsFile::open(raw_file(dir, "ok.st", ok, 8).string()));

  CHECK_THAT(err("len.st", ok, 8, 1u << 20), Contains("exceeds the file size"));
  CHECK_THAT(err("json.st", R"({"t":{"dtype":"F32",)", 0), Contains("not valid JSON"));
  CHECK_THAT(err("arr.st", "[1, 2]", 0), Contains("must start with '{'"));
  CHECK_THAT(err("nodtype.st", R"({"t":{"shape":[2],"data_offsets":[0,8]}})", 8), Contains("'t'") && Contains("dtype"));
  CHECK_THAT(err("noshape.st", R"({"t":{"dtype":"F32","data_offsets":[0,8]}})", 8),
             Contains("'t'") && Contains("shape"));
  CHECK_THAT(err("nooff.st", R"({"t":{"dtype":"F32","shape":[2]}})", 8), Contains("'t'") && Contains("data_offsets"));
  CHECK_THAT(err("negdim.st", R"({"t":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", 8),
             Contains("'t'") && Contains("non-negative"));
  CHECK_THAT(err("dtype.st", R"({"t":{"dtype":"F33","shape":[2],"data_offsets":[0,8]}})", 8),
             Contains("'t'") && Contains("unknown dtype 'F33'"));
  CHECK_THAT(err("span.st", R"({"t":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", 8),
             Contains("'t'") && Contains("span 8"));
  CHECK_THAT(err("f64span.st", R"({"t":{"dtype":"F64","shape":[2],"data_offsets":[0,8]}})", 8),
             Contains("'t'") && Contains("needs 2 x 8"));
  CHECK_THAT(err("trunc.st", ok, 5), Contains("truncated") && Contains("'t'"));
  CHECK_THAT(err("range.st", R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[100,108]}})", 8),
             Contains("'t'") && Contains("hole"));
  CHECK_THAT(
      err("overlap.st",
          R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
          8),
      Contains("'b'") && Contains("overlap") && Contains("'a'"));
  CHECK_THAT(
      err("hole.st",
          R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},"b":{"dtype":"F32","shape":[1],"data_offsets":[8,12]}})",
          12),
      Contains("'b'") && Contains("hole"));
  CHECK_THAT(err("tail.st", ok, 12), Contains("4 bytes after the last tensor"));
  CHECK_THAT(err("backwards.st", R"({"t":{"dtype":"F32","shape":[0],"data_offsets":[8,0]}})", 8),
             Contains("'t'") && Contains("begin after end"));
  CHECK_THAT(
      err("dup.st",
          R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
          8),
      Contains("duplicate key 't'"));
  CHECK_THAT(err("meta.st", R"({"__metadata__":{"k":3}})", 0), Contains("__metadata__") && Contains("'k'"));
  CHECK_THAT(err("field.st", R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":1}})", 8),
             Contains("'t'") && Contains("unknown field 'x'"));

  {
    const fs::path p = dir / "short.st";
    std::ofstream(p, std::ios::binary) << "abc";
    CHECK_THROWS_WITH(SafetensorsFile::open(p.string()), Contains("short.st") && Contains("8-byte header length"));
  }
  CHECK_THROWS_WITH(SafetensorsFile::open((dir / "missing.st").string()), Contains("missing.st"));
  fs::remove_all(dir);
}

TEST_CASE("safetensors: a failed write leaves the old file intact and no temporary", "[safetensors]") {
  const fs::path dir = fresh_dir("atomic");
  const fs::path p = dir / "c.safetensors";
  std::vector<float> a = {1, 2, 3}, b = {4, 5};
  write_safetensors(p.string(), {{"a", {3}, a.data()}});
  const std::string before = slurp(p);

  // Invalid input is refused before anything is written.
  CHECK_THROWS_WITH(write_safetensors(p.string(), {{"x", {2}, b.data()}, {"x", {2}, b.data()}}),
                    Contains("duplicate tensor 'x'"));
  CHECK_THROWS_WITH(write_safetensors(p.string(), {{"x", {2}, nullptr}}), Contains("'x'"));
  CHECK(slurp(p) == before);
  CHECK_FALSE(fs::exists(dir / "c.safetensors.tmp"));

  // A rename that fails (target is a non-empty directory) removes the temporary.
  const fs::path blocked = dir / "blocked";
  fs::create_directories(blocked / "inside");
  CHECK_THROWS_WITH(write_safetensors(blocked.string(), {{"a", {3}, a.data()}}), Contains("rename"));
  CHECK_FALSE(fs::exists(dir / "blocked.tmp"));
  CHECK(fs::is_directory(blocked / "inside"));

  // Overwriting replaces the whole file.
  write_safetensors(p.string(), {{"b", {2}, b.data()}});
  SafetensorsFile f = SafetensorsFile::open(p.string());
  CHECK(f.entries().size() == 1);
  CHECK(f.read_f32("b") == b);
  CHECK_THROWS_WITH(write_safetensors((dir / "no" / "such" / "dir.st").string(), {{"a", {3}, a.data()}}),
                    Contains("cannot create"));
  fs::remove_all(dir);
}

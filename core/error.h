// Errors: every failure is a gxl::Error whose message names the op, file, line or field involved.
#pragma once
#include <sstream>
#include <stdexcept>
#include <string>

namespace gxl {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// fail("matmul", ": inner dims ", 3, " vs ", 4) throws Error("matmul: inner dims 3 vs 4").
template <class... A>
[[noreturn]] void fail(const A&... parts) {
  std::ostringstream os;
  (os << ... << parts);
  throw Error(os.str());
}

#define GXL_CHECK(cond, ...)               \
  do {                                     \
    if (!(cond)) ::gxl::fail(__VA_ARGS__); \
  } while (0)

}  // namespace gxl

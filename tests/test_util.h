// Small helpers shared by the test binaries (header-only, so each binary keeps linking only its area).
#pragma once
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "core/error.h"

namespace gxl::test {

// The message of the gxl::Error that f throws, or "(no error)".
inline std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// A whole file's bytes ("" if it cannot be read).
inline std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace gxl::test

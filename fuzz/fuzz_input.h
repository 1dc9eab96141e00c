// Fuzz harness helpers: most GestureXL parsers read files, so each input is written to one temporary
// file per process (reused across runs) with the extension the parser dispatches on.
// A gxl::Error is the expected outcome of hostile input; anything else escaping (another exception, a
// sanitizer report, a crash) is a finding.
#pragma once
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace gxl::fuzz {

inline std::string input_file(const uint8_t* data, size_t size, const std::string& ext) {
  static std::string dir = [] {
    const char* t = std::getenv("TMPDIR");
    return std::string(t && *t ? t : "/tmp");
  }();
  const std::string path = dir + "/gxl-fuzz-" + std::to_string(::getpid()) + ext;
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace gxl::fuzz

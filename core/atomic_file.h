// Atomic output files: every writer in GestureXL goes through AtomicFile.
// Contract:
// - The bytes go to a fresh temporary created with mkstemps in the output's own folder
//   ("NAME.XXXXXX.tmp"), so its name cannot be an existing file (an input called NAME.tmp included).
// - commit() fsyncs, renames it over the output and syncs the folder; a reader sees the old file or the
//   whole new one, never half of it.
// - Without commit() (an exception, an early return) the destructor removes the temporary.
// - Failures throw gxl::Error starting with `who` and naming the path.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

namespace gxl {

class AtomicFile {
 public:
  AtomicFile(std::string path, std::string who);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, size_t n);
  void write(std::string_view s) { write(s.data(), s.size()); }
  void commit();
  const std::string& temp_path() const { return tmp_; }

 private:
  std::string path_, who_, tmp_;
  int fd_ = -1;
  bool done_ = false;
};

// Whole-buffer convenience: AtomicFile(path, who), write(bytes), commit().
void write_file_atomic(const std::string& path, std::string_view bytes, const std::string& who);

}  // namespace gxl

#include "core/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

#include "core/error.h"

namespace gxl {

AtomicFile::AtomicFile(std::string path, std::string who) : path_(std::move(path)), who_(std::move(who)) {
  GXL_CHECK(!path_.empty(), who_, ": empty output path");
  const std::string suffix = ".tmp";
  std::string templ = path_ + ".XXXXXX" + suffix;
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  fd_ = ::mkstemps(buf.data(), int(suffix.size()));
  GXL_CHECK(fd_ >= 0, who_, ": cannot create a temporary next to '", path_, "': ", std::strerror(errno));
  tmp_ = buf.data();
  ::fchmod(fd_, 0644);  // mkstemps makes it 0600; outputs are ordinary files
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!done_ && !tmp_.empty()) ::unlink(tmp_.c_str());
}

void AtomicFile::write(const void* data, size_t n) {
  GXL_CHECK(fd_ >= 0 && !done_, who_, ": write to '", path_, "' after commit");
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd_, p, n);
    if (w < 0 && errno == EINTR) continue;
    GXL_CHECK(w > 0, who_, ": write error on '", tmp_, "' (for '", path_, "'): ", std::strerror(errno));
    p += w;
    n -= size_t(w);
  }
}

void AtomicFile::commit() {
  GXL_CHECK(fd_ >= 0 && !done_, who_, ": '", path_, "' committed twice");
  GXL_CHECK(::fsync(fd_) == 0, who_, ": fsync failed on '", tmp_, "': ", std::strerror(errno));
  const int fd = fd_;
  fd_ = -1;
  GXL_CHECK(::close(fd) == 0, who_, ": close failed on '", tmp_, "': ", std::strerror(errno));
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  GXL_CHECK(!ec, who_, ": cannot rename '", tmp_, "' to '", path_, "': ", ec.message());
  done_ = true;
  // Make the rename itself durable; failing to sync the folder is not worth an error.
  const std::filesystem::path dir = std::filesystem::path(path_).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

void write_file_atomic(const std::string& path, std::string_view bytes, const std::string& who) {
  AtomicFile f(path, who);
  f.write(bytes);
  f.commit();
}

}  // namespace gxl

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "imucal/input.hpp"

namespace imucal {

Expected<void> write_file_atomic(const std::string& path, std::string_view content) {
  // Temporary in the same folder so that rename() is atomic; never a partial file at `path`.
  std::string tmpl = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) return make_error(ErrorCode::kIo, path + ": cannot create a temporary file: " + std::strerror(errno));
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = std::strerror(errno);
      ::close(fd);
      ::unlink(tmpl.c_str());
      return make_error(ErrorCode::kIo, path + ": write failed: " + why);
    }
    done += static_cast<std::size_t>(n);
  }
  ::fchmod(fd, 0644);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmpl.c_str());
    return make_error(ErrorCode::kIo, path + ": cannot flush the file: " + std::strerror(errno));
  }
  if (::rename(tmpl.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmpl.c_str());
    return make_error(ErrorCode::kIo, path + ": cannot rename the temporary file into place: " + why);
  }
  return {};
}

}  // namespace imucal

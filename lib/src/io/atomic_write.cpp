// Output files: atomic replace for regular files only; devices, FIFOs and stdout written
// directly; symlinks followed (as root, a rename over /dev/null would replace the device).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>

#include "imucal/output_file.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;

constexpr int kMaxSymlinks = 40;           // as the kernel's ELOOP limit
constexpr int kFifoReaderWait_ms = 5000;   // a FIFO with no reader: wait this long for one

std::string errno_text() { return std::strerror(errno); }

Expected<void> write_all(int fd, std::string_view content, const std::string& path) {
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return make_error(ErrorCode::kIo, path + ": write failed: " + errno_text());
    }
    done += static_cast<std::size_t>(n);
  }
  return {};
}

std::string folder_of(const std::string& path) {
  const std::string dir = fs::path(path).parent_path().string();
  return dir.empty() ? "." : dir;
}

// Opens a device or FIFO for writing without blocking forever on a FIFO nobody reads.
Expected<int> open_special(const std::string& path) {
  for (int waited_ms = 0;; waited_ms += 50) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) {
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
      return fd;
    }
    if (errno != ENXIO || waited_ms >= kFifoReaderWait_ms)
      return make_error(ErrorCode::kIo, path + ": cannot open for writing: " +
                                            (errno == ENXIO ? std::string("no process reads this FIFO") : errno_text()));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

Expected<void> write_special(const std::string& path, std::string_view content) {
  auto fd = open_special(path);
  if (!fd) return fd.error();
  auto w = write_all(*fd, content, path);
  ::close(*fd);
  return w;
}

Expected<void> write_stdout(std::string_view content) {
  std::cout.flush();
  std::fflush(stdout);
  return write_all(STDOUT_FILENO, content, "standard output");
}

Expected<void> replace_regular(const std::string& target, std::string_view content, mode_t mode) {
  // Temporary in the target's folder so that rename() is atomic; never a partial file.
  std::string tmpl = (fs::path(folder_of(target)) / (fs::path(target).filename().string() + ".tmp.XXXXXX")).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) return make_error(ErrorCode::kIo, target + ": cannot create a temporary file: " + errno_text());
  if (auto w = write_all(fd, content, target); !w) {
    ::close(fd);
    ::unlink(tmpl.c_str());
    return w;
  }
  ::fchmod(fd, mode);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmpl.c_str());
    return make_error(ErrorCode::kIo, target + ": cannot flush the file: " + why);
  }
  if (::rename(tmpl.c_str(), target.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmpl.c_str());
    return make_error(ErrorCode::kIo, target + ": cannot rename the temporary file into place: " + why);
  }
  return {};
}

std::string type_error(const std::string& path, const struct stat& st) {
  if (S_ISDIR(st.st_mode)) return path + ": is a directory, not a file";
  return path + ": is a socket or another special file, not writable as a file";
}

}  // namespace

std::string resolve_symlinks(const std::string& path) {
  std::string cur = path;
  for (int i = 0; i < kMaxSymlinks; ++i) {
    struct stat st {};
    if (::lstat(cur.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return cur;
    char buf[PATH_MAX];
    const ssize_t n = ::readlink(cur.c_str(), buf, sizeof buf - 1);
    if (n < 0) return cur;
    const fs::path to(std::string(buf, static_cast<std::size_t>(n)));
    cur = to.is_absolute() ? to.string() : (fs::path(cur).parent_path() / to).lexically_normal().string();
  }
  return cur;
}

Expected<void> write_file_atomic(const std::string& path, std::string_view content) {
  if (path == "-") return write_stdout(content);
  const std::string target = resolve_symlinks(path);
  struct stat st {};
  if (::stat(target.c_str(), &st) != 0) return replace_regular(target, content, 0644);
  if (S_ISREG(st.st_mode)) return replace_regular(target, content, st.st_mode & 07777);
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISBLK(st.st_mode)) return write_special(target, content);
  return make_error(ErrorCode::kIo, type_error(path, st));
}

Expected<void> check_writable(const std::string& path) {
  if (path == "-") return {};
  const std::string target = resolve_symlinks(path);
  struct stat st {};
  if (::stat(target.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    if (!S_ISCHR(st.st_mode) && !S_ISFIFO(st.st_mode) && !S_ISBLK(st.st_mode))
      return make_error(ErrorCode::kIo, type_error(path, st));
    if (::access(target.c_str(), W_OK) != 0) return make_error(ErrorCode::kIo, path + ": not writable: " + errno_text());
    return {};
  }
  // Try what the write will do: a new file in the target's folder (as root access() says yes to /proc).
  const std::string dir = folder_of(target);
  std::string probe = (fs::path(dir) / ".imucal-probe.XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0) return make_error(ErrorCode::kIo, path + ": cannot write in the folder " + dir + ": " + errno_text());
  ::close(fd);
  ::unlink(probe.c_str());
  return {};
}

}  // namespace imucal

// Serial ports through termios, with errors that say how to fix them.

#include <fcntl.h>
#include <grp.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

#include "link/link_detail.hpp"

namespace imucal {
namespace {

speed_t baud_constant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 3000000: return B3000000;
    case 4000000: return B4000000;
    default: return 0;
  }
}

std::string permission_help(const std::string& path) {
  struct stat st{};
  std::string grp = "dialout";
  if (::stat(path.c_str(), &st) == 0) {
    if (const struct group* g = ::getgrgid(st.st_gid)) grp = g->gr_name;
  }
  return fmt::format(
      "{}: permission denied. The device belongs to group '{}' and you are not in it: run\n"
      "  sudo usermod -aG {} $USER\n"
      "then log out and in again (or, for this shell only, `newgrp {}`). A udev rule works too, e.g. "
      "/etc/udev/rules.d/99-pixhawk.rules with\n"
      "  SUBSYSTEM==\"tty\", ATTRS{{idVendor}}==\"26ac\", MODE=\"0666\", ENV{{ID_MM_DEVICE_IGNORE}}=\"1\"",
      path, grp, grp, grp);
}

std::string busy_help(const std::string& path) {
  const auto who = processes_holding(path);
  std::string w = who.empty() ? std::string("another program (not visible to this user)") : who.front();
  for (std::size_t i = 1; i < who.size(); ++i) w += ", " + who[i];
  std::string fix = "close it first";
  for (const auto& p : who)
    if (p.find("ModemManager") != std::string::npos)
      fix = "ModemManager probes new ttyACM devices for a few seconds: wait and retry, or stop it "
            "(sudo systemctl stop ModemManager), or add ENV{ID_MM_DEVICE_IGNORE}=\"1\" in a udev rule for the board";
  return fmt::format("{}: in use by {}: {}", path, w, fix);
}

class SerialLink final : public Link {
 public:
  explicit SerialLink(int fd) : fd_(fd) {}
  ~SerialLink() override { ::close(fd_); }
  int fd() const override { return fd_; }
  Expected<std::size_t> read(std::span<std::uint8_t> b) override {
    const ssize_t n = ::read(fd_, b.data(), b.size());
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return std::size_t{0};
    return make_error(ErrorCode::kIo, std::string("serial read failed: ") + std::strerror(errno) +
                                          (errno == EIO || errno == ENODEV ? " (unplugged or rebooting?)" : ""));
  }
  Expected<void> write(std::span<const std::uint8_t> b) override {
    std::size_t off = 0;
    for (int spins = 0; off < b.size() && spins < 200; ++spins) {
      const ssize_t n = ::write(fd_, b.data() + off, b.size() - off);
      if (n > 0) {
        off += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno != EAGAIN && errno != EINTR)
        return make_error(ErrorCode::kIo, std::string("serial write failed: ") + std::strerror(errno));
      ::usleep(1000);
    }
    if (off < b.size()) return make_error(ErrorCode::kIo, "serial write timed out (nobody reads the port?)");
    return {};
  }

 private:
  int fd_;
};

}  // namespace

Expected<std::unique_ptr<Link>> open_serial(const LinkSpec& spec) {
  const std::string& path = spec.path;
  const speed_t speed = baud_constant(spec.baud);
  if (speed == 0) return make_error(ErrorCode::kInvalidArgument, fmt::format("--baud {}: not a standard rate (115200, 921600, ...)", spec.baud));
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == EACCES || e == EPERM) return make_error(ErrorCode::kIo, permission_help(path));
    if (e == EBUSY) return make_error(ErrorCode::kIo, busy_help(path));
    if (e == ENOENT)
      return make_error(ErrorCode::kNotFound, path + ": no such device (is the board plugged in? `imucal-tui --list` shows the boards found)");
    return make_error(ErrorCode::kIo, path + ": " + std::strerror(e));
  }
  // Ground stations lock the port; so do we, so two programs never split the byte stream.
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK) {
    ::close(fd);
    return make_error(ErrorCode::kIo, busy_help(path));
  }
  termios t{};
  if (::tcgetattr(fd, &t) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return make_error(ErrorCode::kIo, path + ": not a serial port (" + why + ")");
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed);
  ::cfsetospeed(&t, speed);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return make_error(ErrorCode::kIo, path + ": cannot set raw mode: " + why);
  }
  ::tcflush(fd, TCIOFLUSH);
  auto link = std::make_unique<SerialLink>(fd);
  for (const std::string& p : processes_holding(path))
    link->warnings.push_back(path + " is also open by " + p + ": it will take bytes away from imucal; close it");
  return std::unique_ptr<Link>(std::move(link));
}

std::vector<std::string> processes_holding(const std::string& device) {
  std::error_code ec;
  const auto target = std::filesystem::canonical(device, ec);
  if (ec) return {};
  return processes_with_fd_to(target);
}

std::vector<std::string> processes_with_fd_to(const std::filesystem::path& target) {
  std::vector<std::string> out;
  std::error_code ec;
  const std::string self = std::to_string(::getpid());
  for (const auto& proc : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string pid = proc.path().filename().string();
    if (pid.empty() || !std::isdigit(static_cast<unsigned char>(pid[0])) || pid == self) continue;
    std::error_code e2;
    for (const auto& fd : std::filesystem::directory_iterator(proc.path() / "fd", e2)) {
      std::error_code e3;
      const auto l = std::filesystem::read_symlink(fd.path(), e3);
      if (!e3 && l == target) {
        std::ifstream comm(proc.path() / "comm");
        std::string name;
        std::getline(comm, name);
        out.push_back(fmt::format("{} (pid {})", name, pid));
        break;
      }
    }
  }
  return out;
}

}  // namespace imucal

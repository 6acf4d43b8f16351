#include "imucal/input.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace imucal {

bool ReaderOptions::is_valid(std::string* why) const {
  if (!(mag_to_gauss > 0)) {
    if (why) *why = "mag unit factor must be positive";
    return false;
  }
  if (assumed_period_s < 0) {
    if (why) *why = "assumed sample period must not be negative";
    return false;
  }
  return true;
}

Expected<std::vector<ChannelRole>> parse_channel_map(std::string_view text) {
  std::vector<ChannelRole> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t c = text.find(',', pos);
    if (c == std::string_view::npos) c = text.size();
    const std::string_view f = text.substr(pos, c - pos);
    pos = c + 1;
    static const std::pair<const char*, ChannelRole> kNames[] = {
        {"-", ChannelRole::kIgnore},  {"t", ChannelRole::kTime_s},   {"ax", ChannelRole::kAccelX},
        {"ay", ChannelRole::kAccelY}, {"az", ChannelRole::kAccelZ},  {"gx", ChannelRole::kGyroX},
        {"gy", ChannelRole::kGyroY},  {"gz", ChannelRole::kGyroZ},   {"mx", ChannelRole::kMagX},
        {"my", ChannelRole::kMagY},   {"mz", ChannelRole::kMagZ},    {"fx", ChannelRole::kFeatureX},
        {"fy", ChannelRole::kFeatureY}, {"fz", ChannelRole::kFeatureZ}};
    bool found = false;
    for (const auto& [n, r] : kNames) {
      if (f == n) {
        out.push_back(r);
        found = true;
      }
    }
    if (!found) {
      return make_error(ErrorCode::kInvalidArgument,
                        "unknown channel '" + std::string(f) +
                            "' (use t, ax, ay, az, gx, gy, gz, mx, my, mz, fx, fy, fz or -)");
    }
  }
  return out;
}

namespace {

struct Mapped {
  const std::byte* data = nullptr;
  std::size_t size = 0;
  int fd = -1;
  ~Mapped() {
    if (data != nullptr && size > 0) ::munmap(const_cast<std::byte*>(data), size);
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Expected<int> open_regular(const std::string& path) {
  // O_NONBLOCK: a FIFO with no writer would block open() forever; it is refused below anyway.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (fd < 0) return make_error(ErrorCode::kIo, path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const std::string what = S_ISDIR(st.st_mode) ? "is a directory" : S_ISFIFO(st.st_mode) ? "is a FIFO" : "is a device or special file";
    ::close(fd);
    return make_error(ErrorCode::kIo, path + ": " + what + ", not a regular file (save the data to a file first)");
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

Expected<std::string> read_text_file(const std::string& path) {
  auto fd = open_regular(path);
  if (!fd) return fd.error();
  std::string out;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(*fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string why = std::strerror(errno);
      ::close(*fd);
      return make_error(ErrorCode::kIo, path + ": read failed: " + why);
    }
    if (n == 0) break;
    out.append(buf, static_cast<std::size_t>(n));
  }
  ::close(*fd);
  return out;
}

Expected<std::string> read_file(const Registry& registry, const std::string& path, SampleSink& sink,
                                const ReaderOptions& options, const std::string& format_hint) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  Mapped m;
  auto fd = open_regular(path);
  if (!fd) return fd.error();
  m.fd = *fd;
  struct stat st {};
  if (::fstat(m.fd, &st) != 0) return make_error(ErrorCode::kIo, path + ": cannot stat: " + std::strerror(errno));
  m.size = static_cast<std::size_t>(st.st_size);
  if (m.size == 0) return make_error(ErrorCode::kFormat, path + ": the file is empty");
  void* p = ::mmap(nullptr, m.size, PROT_READ, MAP_PRIVATE, m.fd, 0);
  if (p == MAP_FAILED) return make_error(ErrorCode::kIo, path + ": cannot map: " + std::strerror(errno));
  m.data = static_cast<const std::byte*>(p);
  ::madvise(p, m.size, MADV_SEQUENTIAL | MADV_WILLNEED);
  const std::span<const std::byte> all(m.data, m.size);

  const ReaderInfo* info = nullptr;
  if (!format_hint.empty()) {
    auto r = registry.reader(format_hint);
    if (!r) return r.error();
    info = *r;
  } else {
    auto r = registry.detect(all.first(std::min<std::size_t>(all.size(), 4096)));
    if (!r) return make_error(r.error().code, path + ": " + r.error().message);
    info = *r;
  }
  sink.on_format(info->name);
  auto reader = info->create(sink, options);
  reader->feed(all);
  reader->finish();
  return info->name;
}

}  // namespace imucal

#include "imucal/input.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <memory>
#include <string_view>
#include <vector>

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

namespace {

// Bytes handed to a reader at a time: memory stays flat whatever the file's size (a 300 MB CSV
// mapped whole and parsed in one piece peaked at 700 MB), and a chunk is still big enough for
// the CSV and DataFlash readers to split it across threads.
constexpr std::size_t kReadChunk = 8u << 20;
// Readers that decode on one thread get chunks that stay in the L2 cache from the copy out of
// the page cache to the decode (8 MB chunks made a 51 MB ULog's --list 3 ms slower, and every
// page of the buffer was faulted in).
constexpr std::size_t kSerialChunk = 256u << 10;

std::size_t chunk_for(std::string_view reader) { return reader == "ulog" ? kSerialChunk : kReadChunk; }

// Reads into buf[from..to) until it is full or the file ends; the end of the data, or an error.
Expected<std::size_t> read_full(int fd, std::byte* buf, std::size_t from, std::size_t to, const std::string& path) {
  std::size_t got = from;
  while (got < to) {
    const ssize_t n = ::read(fd, buf + got, to - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return make_error(ErrorCode::kIo, path + ": read failed at byte " + std::to_string(got) + ": " + std::strerror(errno));
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  return got;
}

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Expected<std::string> read_file(const Registry& registry, const std::string& path, SampleSink& sink,
                                const ReaderOptions& options, const std::string& format_hint) {
  std::string why;
  if (!options.is_valid(&why)) return make_error(ErrorCode::kInvalidArgument, why);
  auto fd = open_regular(path);
  if (!fd) return fd.error();
  Fd f{*fd};
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) return make_error(ErrorCode::kIo, path + ": cannot stat: " + std::strerror(errno));
  if (st.st_size == 0) return make_error(ErrorCode::kFormat, path + ": the file is empty");
  ::posix_fadvise(f.fd, 0, 0, POSIX_FADV_SEQUENTIAL);
  // Not zero-filled: only the pages a read writes are touched.
  const std::size_t cap = std::min<std::size_t>(kReadChunk, static_cast<std::size_t>(st.st_size) + 1);
  std::unique_ptr<std::byte[]> buf(new std::byte[cap]);
  // The first piece names the format, which then sets the chunk size.
  auto n = read_full(f.fd, buf.get(), 0, std::min(cap, kSerialChunk), path);
  if (!n) return n.error();
  if (*n == 0) return make_error(ErrorCode::kFormat, path + ": the file is empty");

  const ReaderInfo* info = nullptr;
  if (!format_hint.empty()) {
    auto r = registry.reader(format_hint);
    if (!r) return r.error();
    info = *r;
  } else {
    auto r = registry.detect(std::span<const std::byte>(buf.get(), std::min<std::size_t>(*n, 4096)));
    if (!r) return make_error(r.error().code, path + ": " + r.error().message);
    info = *r;
  }
  const std::size_t chunk = std::min(cap, chunk_for(info->name));
  if (*n == std::min(cap, kSerialChunk) && chunk > *n) {
    n = read_full(f.fd, buf.get(), *n, chunk, path);  // the rest of a first big chunk
    if (!n) return n.error();
  }
  sink.on_format(info->name);
  ReaderOptions sized = options;
  sized.input_bytes = static_cast<std::uint64_t>(st.st_size);
  auto reader = info->create(sink, sized);
  // Readers take any chunking (they keep a partial record between calls).
  while (*n > 0) {
    reader->feed(std::span<const std::byte>(buf.get(), *n));
    if (*n < chunk) break;
    n = read_full(f.fd, buf.get(), 0, chunk, path);
    if (!n) return n.error();
  }
  reader->finish();
  return info->name;
}

}  // namespace imucal

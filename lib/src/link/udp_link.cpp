// UDP links (SITL, telemetry radios bridged to UDP) and the link-spec parser.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fmt/format.h>

#include "link/link_detail.hpp"

namespace imucal {
namespace {

class UdpLink final : public Link {
 public:
  UdpLink(int fd, bool have_peer, sockaddr_storage peer, socklen_t len) : fd_(fd), have_peer_(have_peer), peer_(peer), len_(len) {}
  ~UdpLink() override { ::close(fd_); }
  int fd() const override { return fd_; }
  Expected<std::size_t> read(std::span<std::uint8_t> b) override {
    sockaddr_storage from{};
    socklen_t fl = sizeof from;
    const ssize_t n = ::recvfrom(fd_, b.data(), b.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNREFUSED) return std::size_t{0};
      return make_error(ErrorCode::kIo, std::string("udp read failed: ") + std::strerror(errno));
    }
    // Listening: answer whoever talks to us (as MAVProxy and QGC do).
    if (!fixed_peer_) have_peer_ = true, peer_ = from, len_ = fl;
    return static_cast<std::size_t>(n);
  }
  Expected<void> write(std::span<const std::uint8_t> b) override {
    if (!have_peer_) return {};  // nobody to talk to yet
    if (::sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&peer_), len_) < 0 && errno != ECONNREFUSED &&
        errno != EAGAIN)
      return make_error(ErrorCode::kIo, std::string("udp send failed: ") + std::strerror(errno));
    return {};
  }
  bool fixed_peer_ = false;

 private:
  int fd_;
  bool have_peer_;
  sockaddr_storage peer_;
  socklen_t len_;
};

}  // namespace

Link::~Link() = default;

std::string LinkSpec::describe() const {
  switch (kind) {
    case Kind::kSerial: return path;
    case Kind::kUdpListen: return fmt::format("udp:{}", port);
    case Kind::kUdpSend: return fmt::format("udpout:{}:{}", path, port);
  }
  return path;
}

Expected<LinkSpec> parse_link_spec(const std::string& text, int baud) {
  LinkSpec s;
  s.baud = baud;
  auto port_of = [&](std::string_view p) -> Expected<int> {
    int v = 0;
    auto [end, ec] = std::from_chars(p.data(), p.data() + p.size(), v);
    if (ec != std::errc() || end != p.data() + p.size() || v <= 0 || v > 65535)
      return make_error(ErrorCode::kInvalidArgument, fmt::format("{}: '{}' is not a UDP port (1..65535)", text, p));
    return v;
  };
  if (text.rfind("udp:", 0) == 0) {
    s.kind = LinkSpec::Kind::kUdpListen;
    std::string_view rest = std::string_view(text).substr(4);
    if (const auto c = rest.rfind(':'); c != std::string_view::npos) s.path = std::string(rest.substr(0, c)), rest = rest.substr(c + 1);
    auto p = port_of(rest);
    if (!p) return p.error();
    s.port = *p;
    return s;
  }
  if (text.rfind("udpout:", 0) == 0) {
    s.kind = LinkSpec::Kind::kUdpSend;
    const std::string_view rest = std::string_view(text).substr(7);
    const auto c = rest.rfind(':');
    if (c == std::string_view::npos || c == 0)
      return make_error(ErrorCode::kInvalidArgument, text + ": expected udpout:HOST:PORT");
    s.path = std::string(rest.substr(0, c));
    auto p = port_of(rest.substr(c + 1));
    if (!p) return p.error();
    s.port = *p;
    return s;
  }
  if (text.empty()) return make_error(ErrorCode::kInvalidArgument, "empty port name");
  s.path = text;
  return s;
}

Expected<std::unique_ptr<Link>> open_udp(const LinkSpec& spec) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  const bool listen = spec.kind == LinkSpec::Kind::kUdpListen;
  const std::string host = spec.path.empty() ? (listen ? "0.0.0.0" : "127.0.0.1") : spec.path;
  addrinfo* res = nullptr;
  if (const int rc = ::getaddrinfo(host.c_str(), std::to_string(spec.port).c_str(), &hints, &res); rc != 0)
    return make_error(ErrorCode::kInvalidArgument, spec.describe() + ": " + ::gai_strerror(rc));
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    ::freeaddrinfo(res);
    return make_error(ErrorCode::kIo, std::string("socket: ") + std::strerror(errno));
  }
  sockaddr_storage peer{};
  std::memcpy(&peer, res->ai_addr, res->ai_addrlen);
  const socklen_t len = static_cast<socklen_t>(res->ai_addrlen);
  ::freeaddrinfo(res);
  if (listen) {
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&peer), len) != 0) {
      const int e = errno;
      ::close(fd);
      return make_error(ErrorCode::kIo, fmt::format("{}: cannot listen: {}{}", spec.describe(), std::strerror(e),
                                                    e == EADDRINUSE ? " (another ground station or MAVProxy listens there)" : ""));
    }
    return std::unique_ptr<Link>(std::make_unique<UdpLink>(fd, false, sockaddr_storage{}, 0));
  }
  auto l = std::make_unique<UdpLink>(fd, true, peer, len);
  l->fixed_peer_ = true;
  return std::unique_ptr<Link>(std::move(l));
}

Expected<std::unique_ptr<Link>> open_link(const LinkSpec& spec) {
  if (spec.kind == LinkSpec::Kind::kSerial) return open_serial(spec);
  return open_udp(spec);
}

}  // namespace imucal

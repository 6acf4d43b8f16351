// UDP links (SITL, telemetry radios bridged to UDP) and the link-spec parser.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <sstream>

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

// Processes with a UDP socket bound to `port` (IPv4 or IPv6), from /proc/net/udp*.
std::vector<std::string> udp_port_holders(int port) {
  std::vector<std::string> out;
  for (const char* table : {"/proc/net/udp", "/proc/net/udp6"}) {
    std::ifstream f(table);
    std::string line;
    std::getline(f, line);  // header
    while (std::getline(f, line)) {
      // "  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid  timeout inode"
      std::istringstream in(line);
      std::string sl, local, remote, st, queues, timer, retr, uid, timeout, inode;
      if (!(in >> sl >> local >> remote >> st >> queues >> timer >> retr >> uid >> timeout >> inode)) continue;
      const auto colon = local.rfind(':');
      int p = -1;
      if (colon != std::string::npos) std::from_chars(local.data() + colon + 1, local.data() + local.size(), p, 16);
      if (p != port || inode == "0") continue;
      for (std::string& who : processes_with_fd_to("socket:[" + inode + "]"))
        if (std::find(out.begin(), out.end(), who) == out.end()) out.push_back(std::move(who));
    }
  }
  return out;
}

// As for a serial port held by another program: who has it, and what to do.
std::string port_in_use(const LinkSpec& spec) {
  const auto who = udp_port_holders(spec.port);
  std::string w = who.empty() ? std::string("another program (not visible to this user)") : who.front();
  for (std::size_t i = 1; i < who.size(); ++i) w += ", " + who[i];
  return fmt::format("{}: UDP port {} is in use by {}: close it first (two listeners on one port would split or steal the vehicle's packets), "
                     "or let that program forward to another port and listen there",
                     spec.describe(), spec.port, w);
}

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
    // No SO_REUSEADDR: with it a second listener binds the same port and the packets are
    // split between the two; the port is exclusive, as a serial port is locked.
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&peer), len) != 0) {
      const int e = errno;
      ::close(fd);
      if (e == EADDRINUSE) return make_error(ErrorCode::kIo, port_in_use(spec));
      return make_error(ErrorCode::kIo, fmt::format("{}: cannot listen: {}", spec.describe(), std::strerror(e)));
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

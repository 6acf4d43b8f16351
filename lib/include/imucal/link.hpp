#pragma once
/// @file link.hpp
/// Byte links to a vehicle: a serial port (termios, raw 8N1, any standard baud; USB CDC
/// ignores the baud) or UDP (`udp:PORT` listens, `udpout:HOST:PORT` sends first). Non-blocking;
/// the caller polls `fd()` and decides when to reopen a link that went away.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"

namespace imucal {

/// What the user typed: a device path, `udp:PORT`, `udpout:HOST:PORT`.
struct LinkSpec {
  enum class Kind { kSerial, kUdpListen, kUdpSend } kind = Kind::kSerial;
  std::string path;  ///< serial device, or UDP host
  int port = 0;      ///< UDP port
  int baud = 115200;
  IMUCAL_EXPORT std::string describe() const;
};
IMUCAL_EXPORT Expected<LinkSpec> parse_link_spec(const std::string& text, int baud = 115200);

class IMUCAL_EXPORT Link {
 public:
  virtual ~Link();
  /// File descriptor to wait on (poll/select) for readable data.
  virtual int fd() const = 0;
  /// Reads what is there without blocking: the count (0 = nothing now), or an error when
  /// the link is gone (unplugged, pty closed): close it and reopen later.
  virtual Expected<std::size_t> read(std::span<std::uint8_t> buffer) = 0;
  virtual Expected<void> write(std::span<const std::uint8_t> bytes) = 0;
  /// Problems found while opening that did not stop it ("also open by ModemManager ...").
  std::vector<std::string> warnings;
};

/// Opens a link. Errors say what to do: permission (the device's group, usermod, a udev
/// rule), a port held by another program (which one), a missing device, a bad baud.
IMUCAL_EXPORT Expected<std::unique_ptr<Link>> open_link(const LinkSpec& spec);

/// Processes (name and pid) that have `device` open, as far as /proc lets us see.
IMUCAL_EXPORT std::vector<std::string> processes_holding(const std::string& device);

}  // namespace imucal

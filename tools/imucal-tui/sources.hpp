#pragma once
// Where a session's bytes or samples come from: a live link (reopened when it goes away, found
// again by USB serial number), or a recorded log replayed at --speed.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "imucal/imucal.hpp"
#include "imucal/link.hpp"
#include "imucal/session.hpp"

namespace imucal::tui {

std::int64_t wall_us();

class Source {
 public:
  virtual ~Source() = default;
  /// Moves bytes/samples between the source and the session for up to `wait_ms`; returns
  /// false when a replay has reached its end.
  virtual bool step(Session& session, int wait_ms) = 0;
  /// The session's clock (wall time live, log time in a replay).
  virtual std::int64_t now_us() const = 0;
  virtual std::string describe() const = 0;
  virtual bool live() const = 0;
};

/// A serial port or UDP link. `usb_serial`: the board's USB serial number, so that it is
/// found again under another /dev/ttyACMn after a reboot.
Expected<std::unique_ptr<Source>> open_live(const LinkSpec& spec, std::string usb_serial, std::vector<std::string>* warnings);

/// Any log the batch tool reads; tlogs go through the session's MAVLink side byte for byte.
/// `speed` 0 = as fast as possible.
Expected<std::unique_ptr<Source>> open_replay(const Registry& registry, const std::string& path, double speed);

}  // namespace imucal::tui

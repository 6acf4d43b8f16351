#pragma once
// A vehicle's sample clock (MAVLink time_boot_ms / time_usec) made monotonic over reboots: a
// reboot restarts it at 0, and the samples after it continue 10 ms after the last one before.
// Small steps back (a frame recorded twice, a reordered frame) are left alone, for the stream
// checks or the session to drop. Used by the live session and the tlog reader alike, so a
// recording read back has the times the session saw.
#include <cstdint>

namespace imucal::plugin {

class DeviceClock {
 public:
  /// A step back larger than this is a restart of the clock.
  static constexpr std::int64_t kRestart_us = 500000;
  /// Device times beyond this (285 years) are damage, clamped to it.
  static constexpr std::int64_t kMax_us = std::int64_t{1} << 53;

  /// The monotonic time of a sample stamped `device_us`; `*restarted` says whether this sample
  /// began a new boot.
  std::int64_t monotonic_us(std::int64_t device_us, bool* restarted = nullptr) {
    device_us = device_us < 0 ? 0 : device_us > kMax_us ? kMax_us : device_us;
    bool r = false;
    // Offsets stay far from overflow whatever a damaged file holds (restarts after 2^60 µs of
    // boots are not followed; those samples go back in time and are dropped downstream).
    if (any_ && device_us < last_device_us_ - kRestart_us && last_device_us_ + offset_us_ < (std::int64_t{1} << 60)) {
      offset_us_ = last_device_us_ + offset_us_ - device_us + 10000;
      r = true;
    }
    if (restarted != nullptr) *restarted = r;
    last_device_us_ = device_us;
    any_ = true;
    return device_us + offset_us_;
  }

 private:
  std::int64_t last_device_us_ = 0, offset_us_ = 0;
  bool any_ = false;
};

}  // namespace imucal::plugin

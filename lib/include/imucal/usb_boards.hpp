#pragma once
/// @file usb_boards.hpp
/// Finding Pixhawk-class boards on USB (docs/live.md, "Boards on USB"): libusb lists the devices
/// (no permission needed, nothing is claimed: cdc_acm keeps the interface), sysfs gives the
/// USB strings and the /dev/ttyACMn of the MAVLink interface, udev's by-id links a stable name.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "imucal/export.hpp"

namespace imucal {

struct UsbBoard {
  std::uint16_t vid = 0, pid = 0;
  std::string manufacturer, product, serial;  ///< USB strings (from sysfs)
  std::string board;                          ///< what the id table or the strings say it is
  std::string tty;                            ///< /dev/ttyACMn of interface 0 (MAVLink), or empty
  std::string by_id;                          ///< /dev/serial/by-id/... link to it, if udev made one
  std::string sysfs_name;                     ///< "1-2.3"
  bool bootloader = false;                    ///< a bootloader: gone in a few seconds, not usable
};

/// The board name for a USB device, or nullopt when it is not a Pixhawk-class flight
/// controller (radios, GPS units and unknown devices): VID/PID table first, then strings.
IMUCAL_EXPORT std::optional<std::string> classify_board(std::uint16_t vid, std::uint16_t pid,
                                                        const std::string& manufacturer,
                                                        const std::string& product);

/// Connected boards. `sysfs_root` and `dev_root` exist for tests (a fake tree); with the
/// defaults libusb enumerates and the real /sys and /dev are read. `note` (may be null)
/// hears why libusb was not used, if it was not.
IMUCAL_EXPORT std::vector<UsbBoard> find_boards(const std::string& sysfs_root = "/sys",
                                                const std::string& dev_root = "/dev",
                                                std::string* note = nullptr);

}  // namespace imucal

// USB discovery: libusb for the device list, sysfs for strings and ttys (docs/live.md, "Boards on USB").

#include "imucal/usb_boards.hpp"

#include <libusb.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

namespace imucal {
namespace {

namespace fs = std::filesystem;

struct IdEntry {
  std::uint16_t vid, pid;  // pid 0: any product of the vendor
  const char* name;
};

// The autopilot ids of QGroundControl's src/comm/USBBoardInfo.json (flight controllers only; radios and GPS units are left out on purpose).
constexpr IdEntry kIds[] = {
    {0x26AC, 0x0010, "PX4 FMU v1"},         {0x26AC, 0x0011, "PX4 FMU v2 / Pixhawk 1"},
    {0x26AC, 0x0012, "PX4 FMU v4 (Pixracer)"}, {0x26AC, 0x0013, "PX4 FMU v4 PRO"},
    {0x26AC, 0x0016, "Pixhawk v2 (old bootloader id)"}, {0x26AC, 0x0021, "AUAV X2.1 FMU V2"},
    {0x26AC, 0x0030, "MindPX FMU v2"},      {0x26AC, 0x0032, "PX4 FMU v5 (Pixhawk 4)"},
    {0x26AC, 0x0040, "TAP v1"},             {0x26AC, 0x0041, "ASC v1"},
    {0x26AC, 0x1001, "AeroCore"},           {0x26AC, 0x0001, "Omnibus F4 SD"},
    {0x3185, 0x0033, "PX4 FMU v5X"},        {0x3185, 0x0035, "PX4 FMU v6X"},
    {0x3185, 0x0038, "PX4 FMU v6C"},        {0x3185, 0x0039, "ARK FMU V6X"},
    {0x3185, 0x003B, "ARK FPV"},            {0x1B8C, 0x0036, "PX4 FMU v6U"},
    {0x3643, 0x001D, "PX4 FMU v6X-RT"},     {0x1FC9, 0x001C, "NXP FMUK66 v3"},
    {0x0483, 0xA32F, "ModalAI FCv1"},       {0x0483, 0xA330, "ModalAI FCv2"},
    {0x0483, 0x0037, "SmartAP AIRLink"},    {0x0483, 0x5740, "ArduPilot (ChibiOS)"},
    {0x1209, 0x5740, "ArduPilot (ChibiOS)"}, {0x1209, 0x5741, "ArduPilot (ChibiOS)"},
    {0x2DAE, 0x1016, "CubeOrange"},         {0x2DAE, 0x0000, "CubePilot"},
    {0x3162, 0x004B, "Holybro Durandal"},   {0x3162, 0x0050, "Holybro Kakute"},
    {0x3162, 0x0000, "Holybro"},            {0x3163, 0x004C, "CUAV"},
    {0x1008, 0x0001, "UVify Core"},         {0x35A7, 0x0001, "ThePeach FCC-K1"},
    {0x35A7, 0x0002, "ThePeach FCC-R1"},
};

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::string s;
  std::getline(f, s);
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

std::uint16_t hex16(const std::string& s) {
  try {
    return static_cast<std::uint16_t>(std::stoul(s, nullptr, 16));
  } catch (...) {
    return 0;
  }
}

bool is_bootloader(const std::string& product) {
  return product.rfind("PX4 BL", 0) == 0 || (product.size() > 3 && product.compare(product.size() - 3, 3, "-BL") == 0);
}

// The tty of the lowest-numbered interface that has one (interface 0 = MAVLink on composite
// ArduPilot boards).
std::string tty_of(const fs::path& devices, const std::string& name, const std::string& dev_root) {
  std::error_code ec;
  std::vector<std::pair<std::string, std::string>> found;  // interface dir, tty
  for (const auto& e : fs::directory_iterator(devices, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(name + ":", 0) != 0) continue;
    std::error_code e2;
    for (const auto& t : fs::directory_iterator(e.path() / "tty", e2)) found.emplace_back(n, t.path().filename().string());
  }
  if (found.empty()) return {};
  std::sort(found.begin(), found.end());
  return dev_root + "/" + found.front().second;
}

std::string by_id_of(const std::string& tty, const std::string& dev_root) {
  if (tty.empty()) return {};
  std::error_code ec;
  const std::string leaf = fs::path(tty).filename().string();
  for (const auto& e : fs::directory_iterator(fs::path(dev_root) / "serial" / "by-id", ec)) {
    std::error_code e2;
    const fs::path t = fs::read_symlink(e.path(), e2);
    if (!e2 && t.filename().string() == leaf) return e.path().string();
  }
  return {};
}

UsbBoard describe(const fs::path& devices, const std::string& name, std::uint16_t vid, std::uint16_t pid,
                  const std::string& dev_root) {
  UsbBoard b;
  const fs::path d = devices / name;
  b.vid = vid, b.pid = pid;
  b.manufacturer = slurp(d / "manufacturer");
  b.product = slurp(d / "product");
  b.serial = slurp(d / "serial");
  b.sysfs_name = name;
  b.tty = tty_of(devices, name, dev_root);
  b.by_id = by_id_of(b.tty, dev_root);
  b.bootloader = is_bootloader(b.product);
  return b;
}

// libusb's view: bus and port chain give the sysfs name ("1-2.3").
std::vector<std::tuple<std::string, std::uint16_t, std::uint16_t>> list_libusb(std::string* note) {
  std::vector<std::tuple<std::string, std::uint16_t, std::uint16_t>> out;
  libusb_context* ctx = nullptr;
  if (const int rc = libusb_init(&ctx); rc != 0) {
    if (note) *note = std::string("libusb unavailable (") + libusb_error_name(rc) + "), listed from sysfs";
    return out;
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor dd{};
    if (libusb_get_device_descriptor(list[i], &dd) != 0) continue;
    std::uint8_t ports[8];
    const int np = libusb_get_port_numbers(list[i], ports, 8);
    if (np <= 0) continue;  // root hubs
    std::string name = std::to_string(libusb_get_bus_number(list[i])) + "-";
    for (int k = 0; k < np; ++k) name += (k ? "." : "") + std::to_string(ports[k]);
    out.emplace_back(name, dd.idVendor, dd.idProduct);
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  if (n < 0 && note) *note = "libusb could not list devices, listed from sysfs";
  return out;
}

}  // namespace

std::optional<std::string> classify_board(std::uint16_t vid, std::uint16_t pid, const std::string& manufacturer,
                                          const std::string& product) {
  for (const IdEntry& e : kIds)
    if (e.vid == vid && e.pid == pid) return std::string(e.name) + (product.empty() ? "" : ": " + product);
  for (const IdEntry& e : kIds)
    if (e.vid == vid && e.pid == 0) return std::string(e.name) + (product.empty() ? "" : ": " + product);
  // QGC's string fallback.
  static const std::regex prod(R"(^(PX4 FMU|PX4 BL FMU|fmuv[2345]$|mRoControlZeroF7|ARK FMU v6X\.x$))");
  if (std::regex_search(product, prod)) return product;
  for (const char* m : {"ArduPilot", "Hex/ProfiCNC", "Holybro", "mRo"})
    if (manufacturer == m) return manufacturer + (product.empty() ? "" : ": " + product);
  return std::nullopt;
}

std::vector<UsbBoard> find_boards(const std::string& sysfs_root, const std::string& dev_root, std::string* note) {
  const fs::path devices = fs::path(sysfs_root) / "bus" / "usb" / "devices";
  std::vector<std::tuple<std::string, std::uint16_t, std::uint16_t>> devs;
  if (sysfs_root == "/sys") devs = list_libusb(note);
  if (devs.empty()) {
    // A fake tree (tests) or no libusb: the same facts from sysfs.
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(devices, ec)) {
      const std::string n = e.path().filename().string();
      if (n.find(':') != std::string::npos || n.rfind("usb", 0) == 0) continue;
      devs.emplace_back(n, hex16(slurp(e.path() / "idVendor")), hex16(slurp(e.path() / "idProduct")));
    }
  }
  std::vector<UsbBoard> out;
  for (const auto& [name, vid, pid] : devs) {
    UsbBoard b = describe(devices, name, vid, pid, dev_root);
    const auto kind = classify_board(vid, pid, b.manufacturer, b.product);
    if (!kind) continue;
    b.board = *kind;
    out.push_back(std::move(b));
  }
  std::sort(out.begin(), out.end(), [](const UsbBoard& a, const UsbBoard& b) { return a.tty < b.tty; });
  return out;
}

}  // namespace imucal

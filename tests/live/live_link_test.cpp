// The live link's pieces that need no vehicle: parameter value encoding (docs/live.md step 3), link
// specs, USB board discovery on a fake sysfs tree (docs/live.md, "Boards on USB"), and a session fed a scripted
// vehicle byte stream.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "imucal/link.hpp"
#include "imucal/mavlink_messages.hpp"
#include "imucal/registry.hpp"
#include "imucal/session.hpp"
#include "imucal/usb_boards.hpp"

using namespace imucal;
using namespace imucal::mavlink;
namespace fs = std::filesystem;

TEST(ParamEncoding, Px4Int32TravelsBytewiseEvenAsASignallingNaN) {
  // 0x7F800001 is a signalling NaN as a float: it must survive untouched.
  for (std::int64_t v : {2818058LL, -1LL, 0x7F800001LL, 0x7FBFFFFFLL, -2147483647LL}) {
    const ParamWire w = encode_param(static_cast<double>(v), ParamType::kInt32, ParamEncoding::kBytewise);
    std::int32_t back;
    std::memcpy(&back, w.bytes, 4);
    EXPECT_EQ(back, static_cast<std::int32_t>(v));
    EXPECT_EQ(decode_param(w, ParamEncoding::kBytewise), static_cast<double>(v));
  }
}

TEST(ParamEncoding, ArduPilotCastsNumerically) {
  const ParamWire w = encode_param(3.0, ParamType::kInt8, ParamEncoding::kCCast);
  float f;
  std::memcpy(&f, w.bytes, 4);
  EXPECT_EQ(f, 3.0f);
  EXPECT_EQ(decode_param(w, ParamEncoding::kCCast), 3.0);
  const ParamWire r = encode_param(-0.125, ParamType::kReal32, ParamEncoding::kBytewise);
  std::memcpy(&f, r.bytes, 4);
  EXPECT_EQ(f, -0.125f);
}

TEST(LinkSpec, ParsesPortsAndRefusesNonsense) {
  auto a = parse_link_spec("udp:14550");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->kind, LinkSpec::Kind::kUdpListen);
  EXPECT_EQ(a->port, 14550);
  auto b = parse_link_spec("udpout:10.0.0.2:14555");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->path, "10.0.0.2");
  EXPECT_EQ(b->port, 14555);
  EXPECT_FALSE(parse_link_spec("udp:99999"));
  EXPECT_FALSE(parse_link_spec("udpout:host"));
  auto c = parse_link_spec("/dev/ttyACM0", 921600);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->baud, 921600);
}

// A free UDP port on this machine (the kernel's pick, released again).
int free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

TEST(Link, UdpPortAlreadyListenedOnIsRefusedNamingThePortAndTheProgram) {
  const int port = free_udp_port();
  const std::string spec = "udp:" + std::to_string(port);
  auto first = open_link(*parse_link_spec(spec));
  ASSERT_TRUE(first) << first.error().message;
  auto second = open_link(*parse_link_spec(spec));
  ASSERT_FALSE(second) << "two listeners on one port";
  EXPECT_NE(second.error().message.find(spec + ": UDP port " + std::to_string(port) + " is in use by"), std::string::npos)
      << second.error().message;
  first->reset();
  EXPECT_TRUE(open_link(*parse_link_spec(spec))) << "the port is free again once closed";

  // Another program holding the port with SO_REUSEADDR, as ground stations do: still refused,
  // and named with its pid.
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(done[1]);
    ::close(ready[0]);
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    const int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    const char ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 ? 'y' : 'n';
    (void)!::write(ready[1], &ok, 1);
    char c;
    (void)!::read(done[0], &c, 1);  // until the parent closes its end
    ::_exit(0);
  }
  ::close(done[0]);
  ::close(ready[1]);
  char ok = 0;
  ASSERT_EQ(::read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, 'y');
  auto third = open_link(*parse_link_spec(spec));
  ::close(done[1]);
  ::waitpid(child, nullptr, 0);
  ASSERT_FALSE(third) << "the other program's SO_REUSEADDR must not let imucal share its port";
  EXPECT_NE(third.error().message.find("(pid " + std::to_string(child) + ")"), std::string::npos) << third.error().message;
}

TEST(Link, MissingDeviceAndBadBaudSayWhat) {
  auto e = open_link(*parse_link_spec("/dev/imucal-no-such-port"));
  ASSERT_FALSE(e);
  EXPECT_NE(e.error().message.find("no such device"), std::string::npos) << e.error().message;
  auto b = open_link(*parse_link_spec("/dev/null", 12345));
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().message.find("12345"), std::string::npos);
  auto n = open_link(*parse_link_spec("/dev/null"));
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("not a serial port"), std::string::npos) << n.error().message;
}

TEST(UsbBoards, TableAndStrings) {
  EXPECT_TRUE(classify_board(0x26AC, 0x0011, "3D Robotics", "PX4 FMU v2.x"));
  EXPECT_TRUE(classify_board(0x2DAE, 0x1234, "Hex/ProfiCNC", "CubeBlack"));  // any product of CubePilot
  EXPECT_TRUE(classify_board(0x9999, 0x0001, "ArduPilot", "MatekH743"));     // by manufacturer string
  EXPECT_FALSE(classify_board(0x0403, 0x6015, "FTDI", "FT231X"));            // a SiK radio, not a board
  EXPECT_FALSE(classify_board(0x1546, 0x01A8, "u-blox", "GPS"));
}

namespace {
void put(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << s << "\n";
}
}  // namespace

TEST(UsbBoards, FindsTtyAndByIdOnAFakeSysfs) {
  const fs::path root = fs::path(IMUCAL_TEST_TMP) / "fake_sysfs";
  fs::remove_all(root);
  const fs::path dev = root / "devices";
  // A CubeOrange with two CDC ports (interface 0 = MAVLink), a SiK radio, and a PX4 bootloader.
  const fs::path cube = root / "sys/bus/usb/devices/1-2.3";
  put(cube / "idVendor", "2dae");
  put(cube / "idProduct", "1016");
  put(cube / "manufacturer", "Hex/ProfiCNC");
  put(cube / "product", "CubeOrange");
  put(cube / "serial", "1F0030000E51373337363134");
  fs::create_directories(root / "sys/bus/usb/devices/1-2.3:1.0/tty/ttyACM1");
  fs::create_directories(root / "sys/bus/usb/devices/1-2.3:1.2/tty/ttyACM2");
  const fs::path radio = root / "sys/bus/usb/devices/1-4";
  put(radio / "idVendor", "0403");
  put(radio / "idProduct", "6015");
  fs::create_directories(root / "sys/bus/usb/devices/1-4:1.0/tty/ttyUSB0");
  const fs::path bl = root / "sys/bus/usb/devices/2-1";
  put(bl / "idVendor", "26ac");
  put(bl / "idProduct", "0032");
  put(bl / "product", "PX4 BL FMU v5.x");
  fs::create_directories(root / "sys/bus/usb/devices/2-1:1.0/tty/ttyACM0");
  fs::create_directories(dev / "serial/by-id");
  fs::create_symlink("../../ttyACM1", dev / "serial/by-id/usb-Hex_ProfiCNC_CubeOrange_1F0030000E51373337363134-if00");
  const auto boards = find_boards((root / "sys").string(), dev.string());
  ASSERT_EQ(boards.size(), 2u);
  EXPECT_TRUE(boards[0].bootloader);
  EXPECT_EQ(boards[1].tty, dev.string() + "/ttyACM1");  // interface 0, not the second port
  EXPECT_EQ(boards[1].serial, "1F0030000E51373337363134");
  EXPECT_NE(boards[1].by_id.find("CubeOrange"), std::string::npos);
  EXPECT_FALSE(boards[1].bootloader);
}

TEST(Session, AsksForStreamsAndParametersOfTheFirmwareItHears) {
  Registry reg = Registry::with_builtins();
  Session s(reg, SessionOptions{});
  std::vector<std::uint8_t> out = s.poll(1000000);
  // The first thing it sends is a heartbeat (PX4 <= 1.14 waits for one), as MAVLink 1.
  ASSERT_GE(out.size(), 8u);
  EXPECT_EQ(out[0], 0xFE);
  EXPECT_EQ(out[5], 0);  // HEARTBEAT
  // An ArduPilot heartbeat as MAVLink 2.
  Sender vehicle(1, 1);
  vehicle.set_version(2);
  auto hb = vehicle.frame(0, heartbeat_payload(2, 3, 0x81, 0, 3));
  s.feed(hb, 1100000);
  out = s.poll(1200000);
  std::vector<std::uint32_t> ids;
  std::vector<std::uint16_t> commands;
  std::vector<int> stream_ids;
  Parser p;
  p.on_frame = [&](const Frame& f) {
    ids.push_back(f.msgid);
    EXPECT_EQ(f.version, 2);  // it answers in MAVLink 2 once it heard MAVLink 2
    if (f.msgid == 76) commands.push_back(get<std::uint16_t>(f.payload, 28)), stream_ids.push_back(static_cast<int>(get<float>(f.payload, 0)));
  };
  p.feed(out);
  EXPECT_NE(std::find(ids.begin(), ids.end(), 21u), ids.end()) << "PARAM_REQUEST_LIST";
  EXPECT_NE(std::find(ids.begin(), ids.end(), 66u), ids.end()) << "REQUEST_DATA_STREAM for ArduPilot";
  EXPECT_NE(std::find(stream_ids.begin(), stream_ids.end(), 27), stream_ids.end()) << "RAW_IMU via SET_MESSAGE_INTERVAL";
  const SessionSnapshot snap = s.snapshot();
  EXPECT_EQ(snap.firmware, "ardupilot");
  EXPECT_EQ(snap.phase, SessionPhase::kParameters);
}

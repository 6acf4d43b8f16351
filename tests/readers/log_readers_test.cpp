// Log readers, write-then-read: small ULog, DataFlash and tlog files made here (appended data,
// dropouts, nested types, bad CRCs), truncation at every byte, hostile formats; and the
// MAVLink codec against the frames pymavlink writes (test vectors from pymavlink).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "imucal/imucal.hpp"
#include "imucal/mavlink.hpp"

namespace imucal {
namespace {

std::span<const std::byte> bytes(const std::string& s) { return {reinterpret_cast<const std::byte*>(s.data()), s.size()}; }

SampleBuffer read_as(const std::string& reader, const std::string& data, std::size_t chunk = 1 << 20) {
  const Registry reg = Registry::with_builtins();
  SampleBuffer buf;
  auto r = (*reg.reader(reader))->create(buf, {});
  const auto all = bytes(data);
  for (std::size_t i = 0; i < all.size(); i += chunk) r->feed(all.subspan(i, std::min(chunk, all.size() - i)));
  r->finish();
  return buf;
}

template <class T>
void put(std::string* s, T v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof v);
}

// ---- ULog ------------------------------------------------------------------------------
void ulog_msg(std::string* s, char type, const std::string& payload) {
  put<std::uint16_t>(s, static_cast<std::uint16_t>(payload.size()));
  s->push_back(type);
  *s += payload;
}

struct UlogSpec {
  bool appended = false;
  std::uint8_t extra_incompat = 0;
  int n = 50;              // samples of instance 0, every 10 ms
  int every1 = 2;          // instance 1 logs every every1-th of them
  bool half_nan = false;   // instance 0's x is NaN in every other sample
};

std::string make_ulog(const UlogSpec& spec) {
  const bool appended = spec.appended;
  const int n = spec.n;
  std::string s("\x55\x4c\x6f\x67\x01\x12\x35", 7);
  s.push_back(1);
  put<std::uint64_t>(&s, 1000);
  std::string flags(40, '\0');
  flags[8] = static_cast<char>((appended ? 1 : 0) | spec.extra_incompat);
  ulog_msg(&s, 'B', flags);
  // A nested type and an array, and trailing padding that is not written.
  ulog_msg(&s, 'F', "vec3:float x;float y;float z;uint8_t[4] _padding0");
  ulog_msg(&s, 'F', "sensor_accel:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
                    "vec3 nested[2];float temperature;uint8_t[7] _padding0");
  std::string p;
  p.push_back(static_cast<char>(std::strlen("float CAL_ACC0_XOFF")));
  p += "float CAL_ACC0_XOFF";
  put<float>(&p, 0.25f);
  ulog_msg(&s, 'P', p);
  std::string info;
  info.push_back(static_cast<char>(std::strlen("char[4] sys_name")));
  info += "char[4] sys_name";
  info += "TEST";
  ulog_msg(&s, 'I', info);
  for (int inst = 0; inst < 2; ++inst) {
    std::string a;
    a.push_back(static_cast<char>(inst));
    put<std::uint16_t>(&a, static_cast<std::uint16_t>(inst));
    a += "sensor_accel";
    ulog_msg(&s, 'A', a);
  }
  auto data = [&](int inst, int k) {
    std::string d;
    put<std::uint16_t>(&d, static_cast<std::uint16_t>(inst));
    put<std::uint64_t>(&d, 1000 + 10000 * static_cast<std::uint64_t>(k));
    put<std::uint64_t>(&d, 990 + 10000 * static_cast<std::uint64_t>(k));
    put<std::uint32_t>(&d, 1234u + static_cast<std::uint32_t>(inst));
    put<float>(&d, spec.half_nan && inst == 0 && k % 2 == 1 ? NAN : 0.5f * static_cast<float>(k));
    put<float>(&d, -1.0f);
    put<float>(&d, -9.8f);
    d.append(2 * 16, '\0');  // nested[2], inner padding present
    put<float>(&d, 25.0f);   // trailing _padding0 not written
    ulog_msg(&s, 'D', d);
  };
  for (int k = 0; k < n; ++k) {
    data(0, k);
    if (k % spec.every1 == 0) data(1, k);
    if (k == 20) {
      std::string o;
      put<std::uint16_t>(&o, 30);
      ulog_msg(&s, 'O', o);
    }
  }
  if (appended) {
    // The writer cut a message short, then appended more data at the file length it recorded.
    std::string cut;
    put<std::uint16_t>(&cut, 40);
    cut += 'D';
    cut += std::string(10, '\x01');
    s += cut;
    const std::uint64_t off = s.size();
    std::memcpy(&s[16 + 3 + 16], &off, 8);  // appended_offsets[0]
    for (int k = n; k < n + 5; ++k) data(0, k);
  }
  return s;
}

std::string make_ulog(bool appended, std::uint8_t extra_incompat = 0, int n = 50) {
  UlogSpec s;
  s.appended = appended, s.extra_incompat = extra_incompat, s.n = n;
  return make_ulog(s);
}

// The log with its data section written a second time (what a logger restart can leave).
std::string repeat_ulog_data(const std::string& log) {
  std::string again;
  for (std::size_t off = 16; off + 3 <= log.size();) {
    std::uint16_t size = 0;
    std::memcpy(&size, log.data() + off, 2);
    if (log[off + 2] == 'D') again += log.substr(off, 3u + size);
    off += 3u + size;
  }
  return log + again;
}

std::string all_warnings(const SampleBuffer& b) {
  std::string w;
  for (const auto& x : b.warnings()) w += x + "\n";
  return w;
}

// Kept samples per instance of one kind, and whether each stream's time rises strictly.
std::vector<std::size_t> counts_in_order(const SampleBuffer& b, SensorKind kind, bool* rising) {
  std::vector<std::size_t> n;
  std::vector<std::int64_t> last;
  *rising = true;
  for (const Sample& s : b.samples()) {
    if (s.id.kind != kind) continue;
    const auto i = static_cast<std::size_t>(s.id.instance);
    if (i >= n.size()) n.resize(i + 1, 0), last.resize(i + 1, INT64_MIN);
    *rising = *rising && s.t_us > last[i];
    last[i] = s.t_us;
    ++n[i];
  }
  return n;
}

TEST(UlogWriteRead, RepeatedDataSectionIsDroppedAndReported) {
  const SampleBuffer b = read_as("ulog", repeat_ulog_data(make_ulog(false)), 7);
  bool rising = false;
  // Written: 50 samples of instance 0, 25 of instance 1, each twice.
  EXPECT_EQ(counts_in_order(b, SensorKind::kAccel, &rising), (std::vector<std::size_t>{50, 25}));
  EXPECT_TRUE(rising);
  const std::string w = all_warnings(b);
  EXPECT_NE(w.find("accel0 (sensor_accel) time goes backwards"), std::string::npos) << w;
  EXPECT_NE(w.find("accel0 (sensor_accel): 50 readings whose time repeats or goes backwards dropped in all"), std::string::npos) << w;
  EXPECT_NE(w.find("accel1 (sensor_accel #1): 25 readings whose time"), std::string::npos) << w;
}

TEST(UlogWriteRead, NonFiniteReadingsAreCountedAndReported) {
  UlogSpec spec;
  spec.half_nan = true;
  const SampleBuffer b = read_as("ulog", make_ulog(spec));
  bool rising = false;
  EXPECT_EQ(counts_in_order(b, SensorKind::kAccel, &rising), (std::vector<std::size_t>{25, 25}));
  const std::string w = all_warnings(b);
  EXPECT_NE(w.find("accel0 (sensor_accel): 25 of 50 readings (50.0 %) are not finite"), std::string::npos) << w;
  EXPECT_EQ(w.find("accel1 (sensor_accel #1): 25 of"), std::string::npos) << w;
}

TEST(UlogWriteRead, StreamFarSlowerThanItsKindIsReported) {
  UlogSpec spec;
  spec.n = 200;
  spec.every1 = 20;  // instance 1 at 5 Hz beside instance 0 at 100 Hz
  const SampleBuffer b = read_as("ulog", make_ulog(spec));
  const std::string w = all_warnings(b);
  EXPECT_NE(w.find("accel1 (sensor_accel #1): 10 readings at 5 Hz, far below the 100 Hz of accel0 (sensor_accel)"),
            std::string::npos) << w;
  // At the normal 2:1 ratio nothing is said.
  EXPECT_EQ(all_warnings(read_as("ulog", make_ulog(false))).find("far below"), std::string::npos);
}

TEST(UlogWriteRead, SamplesDevicesParamsInfoDropouts) {
  const SampleBuffer b = read_as("ulog", make_ulog(false), 7);
  EXPECT_TRUE(b.fatal().empty()) << b.fatal();
  ASSERT_EQ(b.streams().size(), 2u);
  EXPECT_EQ(b.streams()[0].device_id, 1234u);
  EXPECT_EQ(b.streams()[1].device_id, 1235u);
  EXPECT_FALSE(b.streams()[0].calibrated);
  std::size_t n0 = 0, n1 = 0;
  for (const Sample& s : b.samples()) (s.id.instance == 0 ? n0 : n1)++;
  EXPECT_EQ(n0, 50u);
  EXPECT_EQ(n1, 25u);
  EXPECT_EQ(b.samples()[0].t_us, 990);  // timestamp_sample
  EXPECT_EQ(b.samples()[2].value, Vec3(0.5, -1.0, static_cast<double>(-9.8f)));
  EXPECT_DOUBLE_EQ(b.params().at("CAL_ACC0_XOFF"), 0.25);
  EXPECT_EQ(b.info().at("sys_name"), "TEST");
  bool dropout = false;
  for (const auto& w : b.warnings()) dropout = dropout || w.find("1 dropouts (30 ms") != std::string::npos;
  EXPECT_TRUE(dropout);
}

TEST(UlogWriteRead, AppendedDataRestartsAtTheOffset) {
  const SampleBuffer b = read_as("ulog", make_ulog(true));
  std::size_t n0 = 0;
  for (const Sample& s : b.samples()) n0 += s.id.instance == 0;
  EXPECT_EQ(n0, 55u);
  bool said = false;
  for (const auto& w : b.warnings()) said = said || w.find("appended data") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(UlogWriteRead, UnknownIncompatibleFlagsAreRefused) {
  const SampleBuffer b = read_as("ulog", make_ulog(false, 0x02));
  EXPECT_NE(b.fatal().find("incompatible flag bits"), std::string::npos) << b.fatal();
  EXPECT_TRUE(b.samples().empty());
}

TEST(UlogWriteRead, TruncationAtEveryByteNeverCrashesAndKeepsThePrefix) {
  const std::string full = make_ulog(false, 0, 12);
  std::size_t prev = 0;
  for (std::size_t n = 0; n <= full.size(); ++n) {
    const SampleBuffer b = read_as("ulog", full.substr(0, n));
    EXPECT_GE(b.samples().size(), prev) << n;
    prev = b.samples().size();
  }
  EXPECT_EQ(prev, 18u);
}


// A msg_id is looked up in a table: removing a subscription ('R') stops its data, a new
// subscription under the same id (another topic instance) starts a new stream, and data for an
// id never subscribed (one past the table too) is skipped and reported once, at its byte.
TEST(UlogWriteRead, RemovedAndReusedMsgIdsAndUnsubscribedData) {
  std::string s("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8);
  put<std::uint64_t>(&s, 0);
  ulog_msg(&s, 'F', "sensor_accel:uint64_t timestamp;uint32_t device_id;float x;float y;float z");
  auto add = [&](int multi, std::uint16_t id) {
    std::string a;
    a.push_back(static_cast<char>(multi));
    put<std::uint16_t>(&a, id);
    a += "sensor_accel";
    ulog_msg(&s, 'A', a);
  };
  std::uint64_t t = 1000;
  auto data = [&](std::uint16_t id, std::uint32_t dev) {
    std::string d;
    put<std::uint16_t>(&d, id);
    put<std::uint64_t>(&d, t += 1000);
    put<std::uint32_t>(&d, dev);
    for (float v : {0.0f, 0.0f, -9.8f}) put<float>(&d, v);
    ulog_msg(&s, 'D', d);
  };
  add(0, 5);
  for (int k = 0; k < 3; ++k) data(5, 11);
  std::string r;
  put<std::uint16_t>(&r, 5);
  ulog_msg(&s, 'R', r);
  const std::size_t first_orphan = s.size();
  data(5, 11);
  data(300, 11);
  add(1, 5);
  for (int k = 0; k < 4; ++k) data(5, 22);
  for (std::size_t chunk : {std::size_t{1} << 20, std::size_t{5}}) {
    const SampleBuffer b = read_as("ulog", s, chunk);
    EXPECT_TRUE(b.fatal().empty()) << b.fatal();
    ASSERT_EQ(b.streams().size(), 2u) << chunk;
    EXPECT_EQ(b.streams()[0].device_id, 11u);
    EXPECT_EQ(b.streams()[1].device_id, 22u);
    EXPECT_EQ(b.streams()[1].source_instance, 1);
    std::size_t n0 = 0, n1 = 0;
    for (const Sample& x : b.samples()) (x.id.instance == 0 ? n0 : n1)++;
    EXPECT_EQ(n0, 3u) << chunk;
    EXPECT_EQ(n1, 4u) << chunk;
    std::size_t said = 0;
    for (const auto& w : b.warnings()) said += w.find("unsubscribed msg_id") != std::string::npos;
    EXPECT_EQ(said, 1u);
    EXPECT_NE(all_warnings(b).find("byte " + std::to_string(first_orphan) + ": data for an unsubscribed msg_id"), std::string::npos)
        << all_warnings(b);
  }
}
TEST(UlogWriteRead, HostileFormatsAreHarmless) {
  std::string s("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8);
  put<std::uint64_t>(&s, 0);
  ulog_msg(&s, 'F', "a:b x");
  ulog_msg(&s, 'F', "b:a y");                       // recursive
  ulog_msg(&s, 'F', "sensor_accel:uint64_t timestamp;float[99999999] x");  // huge
  std::string a;
  a.push_back(0);
  put<std::uint16_t>(&a, 0);
  a += "sensor_accel";
  ulog_msg(&s, 'A', a);
  std::string a2;
  a2.push_back(0);
  put<std::uint16_t>(&a2, 1);
  a2 += "a";
  ulog_msg(&s, 'A', a2);
  ulog_msg(&s, 'D', std::string("\x00\x00", 2) + std::string(30, '\x7f'));
  ulog_msg(&s, 'D', "");                             // zero-length
  const SampleBuffer b = read_as("ulog", s);
  EXPECT_TRUE(b.samples().empty());
}

// ---- DataFlash ---------------------------------------------------------------------------
std::string df_fmt(std::uint8_t type, std::uint8_t len, const char* name, const char* format, const char* labels) {
  std::string s("\xA3\x95\x80", 3);
  s.push_back(static_cast<char>(type));
  s.push_back(static_cast<char>(len));
  std::string n(name), f(format), l(labels);
  n.resize(4, '\0');
  f.resize(16, '\0');
  l.resize(64, '\0');
  return s + n + f + l;
}

std::string make_df(int n) {
  std::string s = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  s += df_fmt(200, 3 + 8 + 1 + 24, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ");
  s += df_fmt(201, 3 + 8 + 1 + 18, "MAG", "QBhhhhhhhhh", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ");
  for (int k = 0; k < n; ++k) {
    s += std::string("\xA3\x95\xC8", 3);
    put<std::uint64_t>(&s, 1000u * static_cast<std::uint64_t>(k));
    s.push_back(0);
    for (float v : {0.01f, 0.02f, 0.03f, 0.1f * static_cast<float>(k), 0.2f, -9.8f}) put<float>(&s, v);
    s += std::string("\xA3\x95\xC9", 3);
    put<std::uint64_t>(&s, 1000u * static_cast<std::uint64_t>(k));
    s.push_back(0);
    for (std::int16_t v : {200, -100, 400, 10, 20, -30, 0, 0, 0}) put<std::int16_t>(&s, v);
  }
  return s;
}

TEST(DataflashWriteRead, DecodesByFmtAndRecoversRawMag) {
  const SampleBuffer b = read_as("dataflash", make_df(20), 5);
  std::size_t acc = 0, mag = 0;
  for (const Sample& s : b.samples()) {
    if (s.id.kind == SensorKind::kAccel) ++acc;
    if (s.id.kind == SensorKind::kMag) {
      ++mag;
      EXPECT_EQ(s.value, Vec3(0.190, -0.120, 0.430));  // raw = Mag − Ofs (identity DIA), mGauss → gauss
    }
  }
  EXPECT_EQ(acc, 20u);
  EXPECT_EQ(mag, 20u);
}

TEST(DataflashWriteRead, GarbageIsSkippedAndTruncationIsSafe) {
  std::string s = make_df(10);
  std::string bad = s.substr(0, 400) + std::string("\xA3\x95\xFFgarbage\x00\x01", 12) + s.substr(400);
  const SampleBuffer b = read_as("dataflash", bad);
  bool said = false;
  for (const auto& w : b.warnings()) said = said || w.find("corrupt stretches skipped") != std::string::npos;
  EXPECT_TRUE(said);
  EXPECT_GE(b.samples().size(), 27u);  // of 30: only the damaged record is lost
  std::size_t prev = 0;
  for (std::size_t n = 0; n <= s.size(); n += 3) {
    const SampleBuffer t = read_as("dataflash", s.substr(0, n));
    EXPECT_GE(t.samples().size(), prev);
    prev = t.samples().size();
  }
}

TEST(DataflashWriteRead, RepeatedMessagesAndNonFiniteReadingsAreDroppedAndReported) {
  const std::string s = make_df(20);
  const std::size_t data_at = 3 * 89;  // after the three FMT messages
  std::string nan_msg("\xA3\x95\xC8", 3);
  put<std::uint64_t>(&nan_msg, 500000);
  nan_msg.push_back(0);
  for (float v : {0.01f, 0.02f, 0.03f, NAN, 0.2f, -9.8f}) put<float>(&nan_msg, v);
  const SampleBuffer b = read_as("dataflash", s + s.substr(data_at) + nan_msg, 5);
  bool rising = false;
  EXPECT_EQ(counts_in_order(b, SensorKind::kAccel, &rising), std::vector<std::size_t>{20});
  EXPECT_EQ(counts_in_order(b, SensorKind::kGyro, &rising), std::vector<std::size_t>{21});  // the last one's gyro is fine
  EXPECT_EQ(counts_in_order(b, SensorKind::kMag, &rising), std::vector<std::size_t>{20});
  EXPECT_TRUE(rising);
  const std::string w = all_warnings(b);
  EXPECT_NE(w.find("accel0 (IMU): 20 readings whose time repeats or goes backwards dropped in all"), std::string::npos) << w;
  EXPECT_NE(w.find("mag0 (MAG): 20 readings whose time"), std::string::npos) << w;
  EXPECT_NE(w.find("accel0 (IMU): 1 of 41 readings (2.4 %) are not finite"), std::string::npos) << w;
}

// GPS in both generations: GWk/GMS beside TimeUS (Copter 3.3 on), and Week/TimeMS (GPS time
// of week) with the boot time in T (about 2015). UTC instants worked out with Python's datetime.
TEST(DataflashWriteRead, GpsFixesCarryTheirUtcTime) {
  std::string s = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  s += df_fmt(202, 30, "GPS", "QBIHLLf", "TimeUS,Status,GMS,GWk,Lat,Lng,Alt");
  s += df_fmt(203, 26, "GPS2", "BIHLLfI", "Status,TimeMS,Week,Lat,Lng,Alt,T");
  s += std::string("\xA3\x95\xCA", 3);
  put<std::uint64_t>(&s, 140225173);
  s.push_back(3);
  put<std::uint32_t>(&s, 219552200);
  put<std::uint16_t>(&s, 2382);
  put<std::int32_t>(&s, 524556363);
  put<std::int32_t>(&s, 105585815);
  put<float>(&s, 47.77f);
  s += std::string("\xA3\x95\xCB", 3);
  s.push_back(3);
  put<std::uint32_t>(&s, 603882400);
  put<std::uint16_t>(&s, 1871);
  put<std::int32_t>(&s, -353623714);
  put<std::int32_t>(&s, 1491658533);
  put<float>(&s, 590.08f);
  put<std::uint32_t>(&s, 45136);
  const SampleBuffer b = read_as("dataflash", s);
  ASSERT_EQ(b.fixes().size(), 2u);
  EXPECT_EQ(b.fixes()[0].utc_us, 1756817934200000);  // 2025-09-02T12:58:54.2Z
  EXPECT_EQ(b.fixes()[0].t_us, 140225173);
  EXPECT_EQ(b.fixes()[1].utc_us, 1448149465400000);  // 2015-11-21T23:44:25.4Z
  EXPECT_EQ(b.fixes()[1].t_us, 45136000);             // boot time, not the GPS time of week
  EXPECT_NEAR(b.fixes()[1].lat_deg, -35.3623714, 1e-9);
}

// ---- MAVLink / tlog ------------------------------------------------------------------------
std::vector<std::uint8_t> hex(const char* h) {
  std::vector<std::uint8_t> v;
  for (const char* p = h; *p;) {
    while (*p == ' ') ++p;
    if (!*p) break;
    v.push_back(static_cast<std::uint8_t>(std::strtol(std::string(p, 2).c_str(), nullptr, 16)));
    p += 2;
  }
  return v;
}

TEST(Mavlink, EncoderMatchesPymavlinkTestVectors) {
  const std::vector<std::uint8_t> hb = {0, 0, 0, 0, 2, 12, 1, 3, 3};
  EXPECT_EQ(mavlink::encode(2, 0, 1, 1, 0, hb), hex("fd 09 00 00 00 01 01 00 00 00 00 00 00 00 02 0c 01 03 03 08 2d"));
  EXPECT_EQ(mavlink::encode(1, 1, 1, 1, 0, hb), hex("fe 09 01 01 01 00 00 00 00 00 02 0c 01 03 03 78 90"));
  EXPECT_EQ(mavlink::encode(2, 2, 1, 1, 21, std::vector<std::uint8_t>{1, 1}), hex("fd 02 00 00 02 01 01 15 00 00 01 01 47 61"));
  std::vector<std::uint8_t> cmd(33, 0);
  const float p1 = 105, p2 = 5000;
  std::memcpy(cmd.data(), &p1, 4);
  std::memcpy(cmd.data() + 4, &p2, 4);
  cmd[28] = 0xff, cmd[29] = 0x01, cmd[30] = 1, cmd[31] = 1;
  EXPECT_EQ(mavlink::encode(2, 3, 1, 1, 76, cmd),
            hex("fd 20 00 00 03 01 01 4c 00 00 00 00 d2 42 00 40 9c 45 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 ff 01 01 01 c6 f3"));
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(mavlink::crc(check), 0x6F91);
}

TEST(Mavlink, ParserResynchronisesAfterGarbageAndBadCrc) {
  mavlink::Parser p;
  std::vector<mavlink::Frame> got;
  p.on_frame = [&](const mavlink::Frame& f) { got.push_back(f); };
  auto good = hex("fd 09 00 00 00 01 01 00 00 00 00 00 00 00 02 0c 01 03 03 08 2d");
  auto bad = good;
  bad[15] ^= 0xFF;
  std::vector<std::uint8_t> stream = {0x00, 0xFD, 0x13};
  for (auto* f : {&good, &bad, &good}) stream.insert(stream.end(), f->begin(), f->end());
  for (std::uint8_t b : stream) p.feed(std::span<const std::uint8_t>(&b, 1));
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].payload[5], 12);  // autopilot PX4
  EXPECT_GE(p.bad_crc, 1u);
}

TEST(TlogWriteRead, RawImuScaledImuGpsAndBadFrames) {
  std::string t;
  auto rec = [&](std::uint64_t ts, const std::vector<std::uint8_t>& frame) {
    for (int k = 7; k >= 0; --k) t.push_back(static_cast<char>((ts >> (8 * k)) & 0xFF));
    t.append(reinterpret_cast<const char*>(frame.data()), frame.size());
  };
  std::vector<std::uint8_t> hb = {0, 0, 0, 0, 2, 3, 1, 3, 3};  // ArduPilot
  rec(1000, mavlink::encode(2, 0, 1, 1, 0, hb));
  for (int k = 0; k < 10; ++k) {
    std::vector<std::uint8_t> raw(29, 0);
    const std::uint64_t tu = 5000u * static_cast<std::uint64_t>(k + 1);
    std::memcpy(raw.data(), &tu, 8);
    const std::int16_t v[9] = {10, -20, -1000, 1, 2, 3, 200, -100, 400};
    std::memcpy(raw.data() + 8, v, sizeof v);
    auto f = mavlink::encode(k % 2 ? 1 : 2, static_cast<std::uint8_t>(k), 1, 1, 27, raw);
    if (k == 5) f[f.size() - 1] ^= 0x55;  // a bad CRC
    rec(2000 + 1000u * static_cast<std::uint64_t>(k), f);
  }
  const SampleBuffer b = read_as("tlog", t, 3);
  std::size_t acc = 0;
  for (const Sample& s : b.samples()) {
    if (s.id.kind != SensorKind::kAccel) continue;
    ++acc;
    // -1000 mG, truncated toward zero by the firmware, stands for the middle of (-1001, -1000).
    EXPECT_NEAR(s.value.z(), -1000.5e-3 * 9.80665, 1e-12);
  }
  EXPECT_EQ(acc, 9u);
  EXPECT_EQ(b.info().at("firmware"), "ardupilot");
  EXPECT_TRUE(b.streams()[0].calibrated);
  // Filtering by system id: nothing from system 1 when only system 7 is wanted.
  {
    const Registry reg = Registry::with_builtins();
    SampleBuffer f;
    ReaderOptions o;
    o.mavlink_sysid = 7;
    auto r = (*reg.reader("tlog"))->create(f, o);
    r->feed(bytes(t));
    r->finish();
    EXPECT_TRUE(f.samples().empty());
  }
  // The same records again (time going back), and a claimed rate the data do not have.
  {
    std::string again = t;
    std::vector<std::uint8_t> iv(6, 0);
    // "RAW_IMU at 1000 Hz"; the 9 kept were sampled 5 ms apart on the vehicle's clock (one lost
    // to the bad CRC): 8 intervals over 45 ms.
    const std::int32_t interval_us = 1000;
    const std::uint16_t raw_imu = 27;
    std::memcpy(iv.data(), &interval_us, 4);
    std::memcpy(iv.data() + 4, &raw_imu, 2);
    std::string tail = t.substr(8 + 21);  // after the HEARTBEAT record
    for (int k = 7; k >= 0; --k) again.push_back(static_cast<char>((20000ull >> (8 * k)) & 0xFF));
    const auto f = mavlink::encode(2, 0, 1, 1, 244, iv);
    again.append(reinterpret_cast<const char*>(f.data()), f.size());
    const SampleBuffer c = read_as("tlog", again + tail, 3);
    bool rising = false;
    EXPECT_EQ(counts_in_order(c, SensorKind::kAccel, &rising), std::vector<std::size_t>{9});
    EXPECT_TRUE(rising);
    const std::string w = all_warnings(c);
    EXPECT_NE(w.find("accel0 (RAW_IMU): 9 readings whose time repeats or goes backwards dropped in all"), std::string::npos) << w;
    EXPECT_NE(w.find("accel0 (RAW_IMU): 9 readings at " + std::to_string(std::lround(8 / 0.045)) + " Hz, but MESSAGE_INTERVAL of RAW_IMU claims 1000 Hz"),
              std::string::npos) << w;
  }
  std::size_t prev = 0;
  for (std::size_t n = 0; n <= t.size(); ++n) {  // truncation at every byte
    const SampleBuffer c = read_as("tlog", t.substr(0, n));
    EXPECT_GE(c.samples().size(), prev);
    prev = c.samples().size();
  }
}

// The record's timestamp is the host's receive time: a busy host stamps a burst of frames with
// one time. Samples keep the vehicle's own sample time, and a reboot continues after it; a
// SYSTEM_TIME dates the fixes after it.
TEST(TlogWriteRead, SamplesCarryTheVehiclesTimeThroughBurstsAndReboots) {
  std::string t;
  auto rec = [&](std::uint64_t ts, const std::vector<std::uint8_t>& frame) {
    for (int k = 7; k >= 0; --k) t.push_back(static_cast<char>((ts >> (8 * k)) & 0xFF));
    t.append(reinterpret_cast<const char*>(frame.data()), frame.size());
  };
  rec(1000, mavlink::encode(2, 0, 1, 1, 0, std::vector<std::uint8_t>{0, 0, 0, 0, 2, 12, 1, 3, 3}));  // PX4
  std::vector<std::int64_t> device_ms;
  for (int k = 0; k < 40; ++k) device_ms.push_back(60000 + 20 * k);  // 50 Hz
  for (int k = 0; k < 20; ++k) device_ms.push_back(300 + 20 * k);    // after a reboot
  {  // A HIGHRES_IMU 2 s newer than the SCALED_IMU backlog after it: each message keeps its own order.
    std::vector<std::uint8_t> hi(62, 0);
    const std::uint64_t tu = 62000000;
    std::memcpy(hi.data(), &tu, 8);
    const float az = -9.8f;
    std::memcpy(hi.data() + 16, &az, 4);
    hi[60] = 0x07;
    rec(1699999999000000ull, mavlink::encode(2, 200, 1, 1, 105, hi));
  }
  for (std::size_t k = 0; k < device_ms.size(); ++k) {
    std::vector<std::uint8_t> sc(22, 0);  // SCALED_IMU: time_boot_ms, then int16 fields
    const auto ms = static_cast<std::uint32_t>(device_ms[k]);
    std::memcpy(sc.data(), &ms, 4);
    const std::int16_t v[9] = {10, -20, -1000, 1, 2, 3, 200, -100, 400};
    std::memcpy(sc.data() + 4, v, sizeof v);
    // The host received them ten at a time.
    rec(1700000000000000ull + 200000ull * (k / 10), mavlink::encode(2, static_cast<std::uint8_t>(k), 1, 1, 26, sc));
  }
  // A sender that leaves time_boot_ms at 0 (system 2): its readings repeat one time, and all but
  // the first are dropped, said in the warnings.
  for (int k = 0; k < 5; ++k) {
    std::vector<std::uint8_t> sc(22, 0);
    const std::int16_t v[9] = {10, -20, -1000, 1, 2, 3, 200, -100, 400};
    std::memcpy(sc.data() + 4, v, sizeof v);
    const auto f = mavlink::encode(2, static_cast<std::uint8_t>(k), 2, 1, 26, sc);
    rec(1700000010000000ull + 20000ull * static_cast<std::uint64_t>(k), f);
  }
  // SYSTEM_TIME (the vehicle's UTC from its GPS), then a fix: the fix carries that date.
  const std::uint64_t unix_us = 1766000000000000ull;  // 2025-12-17
  std::vector<std::uint8_t> st(12, 0);
  std::memcpy(st.data(), &unix_us, 8);
  rec(1700000009000000ull, mavlink::encode(2, 99, 1, 1, 2, st));
  std::vector<std::uint8_t> gps(30, 0);
  const std::int32_t lat = 473977420, lon = 85455940, alt = 488000;
  std::memcpy(gps.data() + 8, &lat, 4), std::memcpy(gps.data() + 12, &lon, 4), std::memcpy(gps.data() + 16, &alt, 4);
  gps[28] = 3;
  rec(1700000009100000ull, mavlink::encode(2, 100, 1, 1, 24, gps));
  const SampleBuffer b = read_as("tlog", t, 3);
  ASSERT_EQ(b.fixes().size(), 1u);
  EXPECT_EQ(b.fixes()[0].utc_us, static_cast<std::int64_t>(unix_us));
  EXPECT_NEAR(b.fixes()[0].lat_deg, 47.397742, 1e-9);
  std::vector<std::int64_t> got, unstamped, hires;
  int scaled_seen = 0;
  for (const StreamInfo& st : b.streams()) {
    if (st.id.kind != SensorKind::kAccel) continue;
    std::vector<std::int64_t>& into = st.source == "HIGHRES_IMU" ? hires : scaled_seen++ == 0 ? got : unstamped;
    for (const Sample& x : b.samples())
      if (x.id == st.id) into.push_back(x.t_us);
  }
  EXPECT_EQ(hires.size(), 1u);
  EXPECT_EQ(unstamped.size(), 1u) << all_warnings(b);
  EXPECT_NE(all_warnings(b).find("accel2 (SCALED_IMU): 4 readings whose time repeats"), std::string::npos) << all_warnings(b);
  ASSERT_EQ(got.size(), device_ms.size()) << all_warnings(b);
  for (std::size_t k = 0; k < 40; ++k) EXPECT_EQ(got[k], device_ms[k] * 1000);
  // After the reboot: 10 ms after the last sample before it, then the vehicle's spacing.
  const std::int64_t last = device_ms[39] * 1000;
  for (std::size_t k = 40; k < got.size(); ++k) EXPECT_EQ(got[k], last + 10000 + (device_ms[k] - device_ms[40]) * 1000);
  const std::string w = all_warnings(b);
  EXPECT_NE(w.find("restarted (a reboot) in SCALED_IMU"), std::string::npos) << w;
  EXPECT_EQ(w.find("restarted"), w.rfind("restarted")) << w;  // once: the backlog is not a reboot
}

}  // namespace
}  // namespace imucal

namespace imucal {

namespace {
struct AttitudeSink final : imucal::SampleBuffer {
  std::vector<imucal::AttitudeSample> att;
  void on_attitude(const imucal::AttitudeSample& a) override { att.push_back(a); }
};
}  // namespace

TEST(TlogWriteRead, AttitudeAndAttitudeQuaternionAreTheVehiclesAttitude) {
  std::string t;
  auto rec = [&](std::uint64_t ts, const std::vector<std::uint8_t>& frame) {
    for (int k = 7; k >= 0; --k) t.push_back(static_cast<char>((ts >> (8 * k)) & 0xFF));
    t.append(reinterpret_cast<const char*>(frame.data()), frame.size());
  };
  const std::vector<std::uint8_t> hb = {0, 0, 0, 0, 2, 3, 1, 3, 3};  // ArduPilot
  rec(1000, mavlink::encode(2, 0, 1, 1, 0, hb));
  auto attitude = [](std::uint32_t ms, float roll, float pitch, float yaw) {
    std::vector<std::uint8_t> p(28, 0);
    std::memcpy(p.data(), &ms, 4), std::memcpy(p.data() + 4, &roll, 4), std::memcpy(p.data() + 8, &pitch, 4), std::memcpy(p.data() + 12, &yaw, 4);
    return p;
  };
  const float h = static_cast<float>(M_PI / 2);
  rec(2000, mavlink::encode(2, 1, 1, 1, 30, attitude(100, 0, 0, h)));    // yaw 90: the nose points east
  rec(2000, mavlink::encode(2, 2, 255, 190, 30, attitude(150, h, 0, 0)));  // a ground station's: not the vehicle's
  rec(3000, mavlink::encode(2, 3, 1, 1, 30, attitude(200, h, 0, 0)));    // roll 90: the right side points down
  std::vector<std::uint8_t> q(48, 0);
  const std::uint32_t ms = 250;
  const float w = std::cos(h / 2), x = 0, y = std::sin(h / 2), z = 0;  // pitch 90 about y: the nose points up
  std::memcpy(q.data(), &ms, 4), std::memcpy(q.data() + 4, &w, 4), std::memcpy(q.data() + 8, &x, 4), std::memcpy(q.data() + 12, &y, 4),
      std::memcpy(q.data() + 16, &z, 4);
  rec(4000, mavlink::encode(2, 4, 1, 1, 31, q));
  const Registry reg = Registry::with_builtins();
  AttitudeSink sink;
  auto r = (*reg.reader("tlog"))->create(sink, {});
  const auto all = bytes(t);
  r->feed(all);
  r->finish();
  ASSERT_EQ(sink.att.size(), 3u);
  EXPECT_EQ(sink.att[0].source, "ATTITUDE");
  EXPECT_EQ(sink.att[0].t_us, 100000);  // the vehicle's time_boot_ms, not the record's host time
  EXPECT_NEAR((sink.att[0].body_to_ned * Vec3::UnitX() - Vec3::UnitY()).norm(), 0, 1e-6);
  EXPECT_EQ(sink.att[1].t_us, 200000);
  EXPECT_NEAR((sink.att[1].body_to_ned * Vec3::UnitY() - Vec3::UnitZ()).norm(), 0, 1e-6);
  EXPECT_EQ(sink.att[2].source, "ATTITUDE_QUATERNION");
  EXPECT_EQ(sink.att[2].t_us, 250000);
  EXPECT_NEAR((sink.att[2].body_to_ned * Vec3::UnitX() - Vec3(0, 0, -1)).norm(), 0, 1e-6);
}

}  // namespace imucal

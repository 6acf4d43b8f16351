// Readers: any chunking gives the same samples; values parse to the last bit; every kind of
// bad row is dropped and reported with its line; files written here per docs/readers.md.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "imucal/imucal.hpp"
#include "support/mat_writer.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

std::span<const std::byte> bytes(const std::string& s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

SampleBuffer read_with(const std::string& reader, const std::string& data, std::size_t chunk,
                       ReaderOptions o = {}) {
  const Registry reg = Registry::with_builtins();
  SampleBuffer buf;
  auto r = (*reg.reader(reader))->create(buf, o);
  const auto all = bytes(data);
  for (std::size_t i = 0; i < all.size(); i += chunk) r->feed(all.subspan(i, std::min(chunk, all.size() - i)));
  r->finish();
  return buf;
}

std::string make_csv(int rows, std::vector<std::array<double, 10>>* truth) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0, 3);
  std::string s = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  char line[512];
  for (int i = 0; i < rows; ++i) {
    std::array<double, 10> v;
    v[0] = i * 0.01;
    for (int k = 1; k < 10; ++k) v[k] = n(rng);
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", v[0], v[1], v[2],
                  v[3], v[4], v[5], v[6], v[7], v[8], v[9]);
    s += line;
    truth->push_back(v);
  }
  return s;
}

TEST(CsvReader, AnyChunkingGivesTheSameSamplesToTheLastBit) {
  std::vector<std::array<double, 10>> truth;
  const std::string csv = make_csv(500, &truth);
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, std::size_t{4096}, csv.size()}) {
    SampleBuffer b = read_with("csv", csv, chunk);
    ASSERT_EQ(b.samples().size(), 1500u) << "chunk " << chunk;
    EXPECT_TRUE(b.warnings().empty());
    for (std::size_t i = 0; i < 500; ++i) {
      const Sample& a = b.samples()[3 * i];
      EXPECT_EQ(a.id.kind, SensorKind::kAccel);
      EXPECT_EQ(a.t_us, std::llround(truth[i][0] * 1e6));
      EXPECT_EQ(a.value.x(), truth[i][1]);
      EXPECT_EQ(b.samples()[3 * i + 2].value.z(), truth[i][9]);
    }
  }
}

TEST(CsvReader, ParallelParseEqualsSerialParse) {
  std::vector<std::array<double, 10>> truth;
  const std::string csv = make_csv(60000, &truth);  // > 4 MiB: split across threads
  ReaderOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const SampleBuffer a = read_with("csv", csv, csv.size(), one), b = read_with("csv", csv, csv.size(), two);
  ASSERT_EQ(a.samples().size(), b.samples().size());
  for (std::size_t i = 0; i < a.samples().size(); ++i) {
    ASSERT_EQ(a.samples()[i].t_us, b.samples()[i].t_us);
    ASSERT_EQ(a.samples()[i].value, b.samples()[i].value);
  }
}

TEST(CsvReader, BadRowsAreDroppedAndReportedWithTheirLine) {
  const std::string csv =
      "t,ax,ay,az,mx,my,mz\n"
      "0.00,0,0,-9.8,0.2,0,0.4\n"      // 2 ok
      "0.01,nan,0,-9.8,0.2,0,0.4\n"    // 3 accel NaN, mag ok
      "0.02,0,0,-9.8,inf,0,0.4\n"      // 4 mag Inf, accel ok
      "0.03,0,,-9.8,0.2,0,0.4\n"       // 5 accel partly empty
      "0.04,0,0,-9.8,,,\n"             // 6 mag not sampled: fine
      "0.05,0,0\n"                     // 7 wrong field count
      "0.035,0,0,-9.8,0.2,0,0.4\n"     // 8 accel time backwards (mag fine)
      "0.05,0,0,-9.8,0.2,0,0.4\n"      // 9 ok
      "0.05,0,0,-9.8,0.2,0,0.4\n"      // 10 repeated time
      "abc,0,0,-9.8,0.2,0,0.4\n"       // 11 bad time
      "0.07,0,0,-9.8,0.2,0,0.";        // 12 unterminated last line
  SampleBuffer b = read_with("csv", csv, 5);
  std::string all;
  for (const auto& w : b.warnings()) all += w + "\n";
  for (const char* want : {"line 3: ax = \"nan\"", "line 4: mx = \"inf\"", "line 5: ax..az partly empty",
                           "line 7: expected 7 fields", "line 8: accel time goes backwards",
                           "line 10: accel time repeats", "line 11: time field", "line 12: the file does not end"}) {
    EXPECT_NE(all.find(want), std::string::npos) << want << "\nin:\n" << all;
  }
  std::size_t acc = 0, mag = 0;
  for (const Sample& s : b.samples()) (s.id.kind == SensorKind::kAccel ? acc : mag)++;
  EXPECT_EQ(acc, 5u);  // lines 2, 4, 6, 9, 12
  EXPECT_EQ(mag, 6u);  // lines 2, 3, 5, 8, 9, 12
  EXPECT_TRUE(b.fatal().empty());
}

TEST(CsvReader, Utf8ByteOrderMarkDoesNotHideTheTimeColumn) {
  std::vector<std::array<double, 10>> truth;
  const std::string csv = "\xEF\xBB\xBF" + make_csv(50, &truth);
  const Registry reg = Registry::with_builtins();
  EXPECT_EQ((*reg.detect(bytes(csv)))->name, "csv");
  for (std::size_t chunk : {std::size_t{1}, std::size_t{2}, std::size_t{5}, csv.size()}) {
    SampleBuffer b = read_with("csv", csv, chunk);
    EXPECT_TRUE(b.warnings().empty()) << b.warnings().front();  // no "no t column"
    ASSERT_EQ(b.samples().size(), 150u) << "chunk " << chunk;
    for (std::size_t i = 0; i < 50; ++i) EXPECT_EQ(b.samples()[3 * i].t_us, std::llround(truth[i][0] * 1e6));
  }
}

TEST(CsvReader, HeaderWithoutSensorColumnsIsFatal) {
  SampleBuffer b = read_with("csv", "time,foo,bar\n1,2,3\n", 100);
  EXPECT_NE(b.fatal().find("header names none"), std::string::npos) << b.fatal();
  SampleBuffer c = read_with("csv", "t,ax,ay\n1,2,3\n", 100);
  EXPECT_NE(c.fatal().find("only some of ax,ay,az"), std::string::npos) << c.fatal();
}

std::string psp_file(bool v01, int n, const std::vector<std::vector<float>>& recs, std::size_t cut = 0) {
  std::string s = v01 ? "MWLOGV01" : "MWLOG";
  const std::uint32_t t = 946684800;
  s.append(reinterpret_cast<const char*>(&t), 4);
  s.push_back(static_cast<char>(n));
  s.push_back(2);  // single
  const std::uint16_t rec = static_cast<std::uint16_t>(4 * n);
  s.append(reinterpret_cast<const char*>(&rec), 2);
  std::uint64_t ts = 1000000;
  for (const auto& r : recs) {
    s.append(reinterpret_cast<const char*>(r.data()), 4 * r.size());
    if (!v01) {
      s.append(reinterpret_cast<const char*>(&ts), 8);
      ts += 5000;
    }
  }
  if (cut) s.resize(s.size() - cut);
  return s;
}

TEST(PspReader, ReadsBothLayoutsWithFeaturePoints) {
  std::vector<std::vector<float>> recs;
  for (int i = 0; i < 50; ++i) {
    std::vector<float> r = {0.1f * i, -0.2f, -9.8f, 0, 0, 0};
    if (i % 10 == 9) r[3] = 0.5f, r[4] = 0.25f, r[5] = -9.75f;
    recs.push_back(r);
  }
  for (bool v01 : {true, false}) {
    SampleBuffer b = read_with("psp", psp_file(v01, 6, recs), 13);
    EXPECT_TRUE(b.fatal().empty()) << b.fatal();
    ASSERT_EQ(b.samples().size(), 50u);
    EXPECT_EQ(b.samples()[7].value.x(), static_cast<double>(0.1f * 7));
    ASSERT_EQ(b.features().size(), 5u);
    EXPECT_EQ(b.features()[0].mean, Vec3(0.5, 0.25, static_cast<double>(-9.75f)));
    if (!v01) {
      EXPECT_EQ(b.samples()[2].t_us, 1010000);
    } else {
      EXPECT_EQ(b.samples()[2].t_us, 20000);  // assumed 100 Hz, said in a warning
    }
  }
}

TEST(PspReader, TruncatedRecordIsDroppedAndReported) {
  std::vector<std::vector<float>> recs(10, std::vector<float>{1, 2, 3});
  SampleBuffer b = read_with("psp", psp_file(false, 3, recs, 5), 1000);
  EXPECT_EQ(b.samples().size(), 9u);
  bool said = false;
  for (const auto& w : b.warnings()) said = said || w.find("truncated last record") != std::string::npos;
  EXPECT_TRUE(said);
  SampleBuffer h = read_with("psp", std::string("MWLOGV01\0\0", 10), 1000);
  EXPECT_NE(h.fatal().find("truncated header"), std::string::npos);
}

TEST(MatReader, ReadsAccRawAndMagMatricesInBothOrientations) {
  const std::string p1 = test::tmp_path("acc_3xn.mat"), p2 = test::tmp_path("mag_nx3.mat");
  std::vector<double> acc;  // 3×4 column-major: columns are poses
  for (int k = 0; k < 4; ++k)
    for (int a = 0; a < 3; ++a) acc.push_back(k * 10 + a);
  ASSERT_TRUE(test::write_mat(p1, "AccRaw", 3, 4, acc));
  std::vector<double> mag(15);  // 5×3 column-major: rows are samples
  for (int r = 0; r < 5; ++r)
    for (int a = 0; a < 3; ++a) mag[a * 5 + r] = r + 0.1 * a;
  ASSERT_TRUE(test::write_mat(p2, "mag", 5, 3, mag));
  const Registry reg = Registry::with_builtins();
  SampleBuffer a, m;
  ASSERT_EQ(*read_file(reg, p1, a), "mat");
  ASSERT_EQ(a.features().size(), 4u);
  EXPECT_EQ(a.features()[2].mean, Vec3(20, 21, 22));
  ASSERT_TRUE(read_file(reg, p2, m));
  ASSERT_EQ(m.samples().size(), 5u);
  EXPECT_EQ(m.samples()[3].id.kind, SensorKind::kMag);
  EXPECT_EQ(m.samples()[3].value, Vec3(3, 3.1, 3.2));
}

TEST(MatReader, AmbiguousOrMissingVariablesAreExplained) {
  const std::string p = test::tmp_path("x.mat");
  ASSERT_TRUE(test::write_mat(p, "whatever", 3, 5, std::vector<double>(15, 1.0)));
  const Registry reg = Registry::with_builtins();
  SampleBuffer a;
  ASSERT_TRUE(read_file(reg, p, a));
  EXPECT_NE(a.fatal().find("--sensors"), std::string::npos) << a.fatal();
  SampleBuffer b;
  ReaderOptions o;
  o.mat_variable = "nope";
  ASSERT_TRUE(read_file(reg, p, b, o));
  EXPECT_NE(b.fatal().find("no variable 'nope'"), std::string::npos) << b.fatal();
}

TEST(ImutkReader, ReadsTimeAndThreeColumns) {
  const std::string t = "2.9840000e-02   3.3108000e+04   3.3334000e+04   3.6432000e+04\n"
                        "3.9840000e-02   3.3109000e+04   3.3333000e+04   3.6431000e+04\n";
  SampleBuffer b = read_with("imutk_text", t, 3);
  ASSERT_EQ(b.samples().size(), 2u);
  EXPECT_EQ(b.samples()[0].t_us, 29840);
  EXPECT_EQ(b.samples()[1].value, Vec3(33109, 33333, 36431));
}

TEST(ImutkReader, Utf8ByteOrderMarkIsIgnored) {
  const std::string t = "\xEF\xBB\xBF" "0.5 1 2 3\n0.6 1 2 3\n";
  const Registry reg = Registry::with_builtins();
  EXPECT_EQ((*reg.detect(bytes(t)))->name, "imutk_text");
  SampleBuffer b = read_with("imutk_text", t, 2);
  ASSERT_EQ(b.samples().size(), 2u);
  EXPECT_EQ(b.samples()[0].t_us, 500000);
  EXPECT_TRUE(b.warnings().empty());
}

TEST(ImutkReader, TimeOutOfOrderIsDroppedAndReportedAsInEveryReader) {
  const std::string t = "0.01 1 2 3\n0.02 1 2 3\n0.015 1 2 3\n0.02 1 2 3\n0.03 1 2 3\n";
  SampleBuffer b = read_with("imutk_text", t, 4);
  ASSERT_EQ(b.samples().size(), 3u);  // lines 1, 2, 5
  ASSERT_EQ(b.warnings().size(), 2u);
  EXPECT_EQ(b.warnings()[0], "line 3: accel time goes backwards (15000 us after 20000 us); reading dropped");
  EXPECT_EQ(b.warnings()[1], "line 4: accel time repeats (20000 us after 20000 us); reading dropped");
}

TEST(Detection, FormatsAreRecognisedByContentNotName) {
  const Registry reg = Registry::with_builtins();
  EXPECT_EQ((*reg.detect(bytes("t,ax,ay,az\n1,2,3,4\n")))->name, "csv");
  EXPECT_EQ((*reg.detect(bytes("1 2 3 4\n")))->name, "imutk_text");
  EXPECT_EQ((*reg.detect(bytes(std::string("MWLOGV01xxxxxxxxxx"))))->name, "psp");
  auto png = reg.detect(bytes("\x89PNG\r\n\x1a\n...."));
  ASSERT_FALSE(png);
  EXPECT_NE(png.error().message.find("unrecognised format"), std::string::npos);
  EXPECT_FALSE(reg.detect({}));
}

}  // namespace
}  // namespace imucal

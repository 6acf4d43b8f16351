// The CSV reader's quick paths against the plain ones: its decimal parser gives std::from_chars'
// bits for every string; a big chunk parsed on two threads, cut anywhere (inside a line, inside a
// number), gives the serial parse's samples and warnings; tiny and truncated files say where.
#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <random>

#include "imucal/imucal.hpp"
#include "plugins/readers/csv/decimal.hpp"

namespace imucal {
namespace {

std::span<const std::byte> bytes(const std::string& s) { return {reinterpret_cast<const std::byte*>(s.data()), s.size()}; }

struct Read {
  std::vector<Sample> samples;
  std::vector<std::string> warnings;
  std::string fatal;
};

Read read_csv(const std::string& data, std::size_t chunk, unsigned threads) {
  const Registry reg = Registry::with_builtins();
  SampleBuffer buf;
  ReaderOptions o;
  o.threads = threads;
  auto r = (*reg.reader("csv"))->create(buf, o);
  const auto all = bytes(data);
  for (std::size_t i = 0; i < all.size(); i += chunk) r->feed(all.subspan(i, std::min(chunk, all.size() - i)));
  r->finish();
  return {buf.samples(), buf.warnings(), buf.fatal()};
}

void expect_same(const Read& a, const Read& b, const std::string& what) {
  ASSERT_EQ(a.samples.size(), b.samples.size()) << what;
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EQ(a.samples[i].t_us, b.samples[i].t_us) << what << " sample " << i;
    ASSERT_EQ(a.samples[i].id, b.samples[i].id) << what << " sample " << i;
    ASSERT_EQ(std::memcmp(a.samples[i].value.data(), b.samples[i].value.data(), sizeof(double) * 3), 0) << what << " sample " << i;
  }
  EXPECT_EQ(a.warnings, b.warnings) << what;
  EXPECT_EQ(a.fatal, b.fatal) << what;
}

void expect_as_from_chars(const std::string& s) {
  double want = -12345, got = -12345;
  const auto w = std::from_chars(s.data(), s.data() + s.size(), want);
  const auto g = csv::parse_decimal(s.data(), s.data() + s.size(), &got);
  ASSERT_EQ(w.ec, g.ec) << s;
  if (w.ec != std::errc()) return;
  ASSERT_EQ(w.ptr - s.data(), g.ptr - s.data()) << s;
  ASSERT_EQ(std::memcmp(&want, &got, sizeof want), 0) << s << ": " << want << " vs " << got;
}

TEST(CsvDecimal, EveryStringParsesToFromCharsBits) {
  for (const char* s : {"0", "-0", "0.0", "-0.000460", "1.", ".5", "-.5", ".", "-", "", "e5", "1e", "1e+", "1e-", "1e5",
                        "1E-5", "1.5e-3x", "1e22", "1e23", "1e-22", "1e-23", "123456789012345678", "1234567890123456789",
                        "12345678901234567890", "9007199254740993", "9007199254740992", "0.1,2", "3.14 ", "inf", "nan",
                        "-infinity", "0x1p3", "1e0400", "00000000000000000000001", "1.7976931348623157e308", "5e-324",
                        "4.9406564584124654e-324", "+1", "1..2", "1.2.3", "1e5e5", "1,5"})
    expect_as_from_chars(s);
  std::mt19937_64 rng(16);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> prec(1, 19), ex(-30, 30);
  char buf[64];
  for (int i = 0; i < 200000; ++i) {
    const double v = u(rng) * std::pow(10.0, ex(rng));
    const int p = prec(rng);
    switch (i % 3) {
      case 0: std::snprintf(buf, sizeof buf, "%.*g", p, v); break;
      case 1: std::snprintf(buf, sizeof buf, "%.*f", p % 12, v); break;
      default: std::snprintf(buf, sizeof buf, "%.*e", p, v); break;
    }
    expect_as_from_chars(buf);
  }
}

// Numbers followed by more of the row, as the reader sees them (eight bytes read at a time):
// digit runs of every length 0..40 next to every byte value, against from_chars.
TEST(CsvDecimal, DigitRunsBeforeAnyByteParseToFromCharsBits) {
  std::mt19937_64 rng(17);
  std::uniform_int_distribution<int> digit(0, 9), len(0, 40), byte(0, 255);
  for (int i = 0; i < 100000; ++i) {
    std::string s;
    if (i % 5 == 0) s += '-';
    for (int k = len(rng); k > 0; --k) s += static_cast<char>('0' + digit(rng));
    if (i % 2 == 0) {
      s += '.';
      for (int k = len(rng) / 2; k > 0; --k) s += static_cast<char>('0' + digit(rng));
    }
    s += static_cast<char>(byte(rng));  // the byte that ends the run (a digit too, sometimes)
    for (int k = byte(rng) % 12; k > 0; --k) s += i % 3 == 0 ? static_cast<char>(byte(rng)) : static_cast<char>('0' + digit(rng));
    expect_as_from_chars(s);
    expect_as_from_chars(s + ",0.0511657,0.1510877\n");
  }
}

// 5 MiB of rows (two threads split it) with bad rows, an empty line and a CRLF among them.
std::string big_csv() {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 3);
  std::string s = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  char line[512];
  for (int i = 0; s.size() < (5u << 20); ++i) {
    if (i == 20000) s += "0.5,oops,1,2,3,4,5,6,7,8\n";
    if (i == 31000) s += "\n";
    if (i == 40000) s += "1,2,3\n";
    std::snprintf(line, sizeof line, "%.6f,%.9g,%.9g,%.9g,%.7g,%.7g,%.7g,%.17g,%.17g,%.17g%s\n", i * 0.001, n(rng), n(rng), n(rng),
                  n(rng), n(rng), n(rng), n(rng), n(rng), n(rng), i == 25000 ? "\r" : "");
    s += line;
  }
  return s;
}

TEST(CsvParallel, ChunksCutAnywhereGiveTheSerialParse) {
  const std::string csv = big_csv();
  const Read serial = read_csv(csv, csv.size(), 1);
  ASSERT_GT(serial.samples.size(), 100000u);
  ASSERT_GE(serial.warnings.size(), 2u);  // "oops" (its time goes backwards too) and the short row, with their lines
  EXPECT_NE(serial.warnings[0].find("line 20002"), std::string::npos) << serial.warnings[0];
  // Whole file on two threads; 4.5 MiB + odd chunks so that reads end inside lines and numbers.
  expect_same(serial, read_csv(csv, csv.size(), 2), "whole, 2 threads");
  for (std::size_t chunk : {std::size_t{(9u << 19) + 1}, std::size_t{(4u << 20) + 17}, std::size_t{(6u << 20) - 3}})
    expect_same(serial, read_csv(csv, chunk, 2), "chunk " + std::to_string(chunk));
}

TEST(CsvParallel, TruncatedLastLineAndTinyFilesSayWhere) {
  std::string csv = big_csv();
  csv.resize(csv.size() - 9);  // the last row cut inside a number, no newline
  const Read serial = read_csv(csv, csv.size(), 1);
  expect_same(serial, read_csv(csv, csv.size(), 2), "truncated, 2 threads");
  EXPECT_TRUE(std::any_of(serial.warnings.begin(), serial.warnings.end(),
                          [](const std::string& w) { return w.find("does not end with a newline") != std::string::npos; }));
  const Read one = read_csv("t", 1, 2);
  EXPECT_TRUE(one.samples.empty());
  EXPECT_NE(one.fatal.find("line 1"), std::string::npos) << one.fatal;
}

}  // namespace
}  // namespace imucal

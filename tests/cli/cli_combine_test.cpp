// imucal-batch --combine as a user runs it: one JSON and one export for several logs, named
// after the first; usage errors for one input and --list; logs of another vehicle refused with
// exit 1 and no file written.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

#include <fmt/format.h>

#include "flight_log.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/imucal.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;

int batch(const std::string& args, std::string* out) { return test::run(std::string(IMUCAL_BATCH_EXE) + " " + args, out); }

std::string write_flight(const fs::path& dir, const std::string& name, sim::FlightSpec s) {
  const sim::FlightPlace place;
  auto f = expected_field(GeoPosition{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"});
  EXPECT_TRUE(f);
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary) << sim::flight_dataflash(sim::simulate_flight(s), place);
  return path;
}

fs::path fresh(const std::string& name) {
  const fs::path d = fs::path(IMUCAL_TEST_TMP) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

sim::FlightSpec flight(std::uint32_t seed, bool banked) {
  sim::FlightSpec s;
  s.vehicle_seed = 77, s.seed = seed, s.duration_s = 200;
  if (banked) s.bank_deg = 35, s.pitch_deg = 12, s.load_swing = 0;
  return s;
}

TEST(CliCombine, WritesOneJsonAndOneExportNamingEveryInput) {
  const fs::path d = fresh("combine_ok");
  const std::string a = write_flight(d, "f1.bin", flight(1, false)), b = write_flight(d, "f2.bin", flight(2, true));
  std::string out;
  ASSERT_EQ(batch(fmt::format("--combine --sensors mag --out {}/out --export ardupilot {} {}", d.string(), a, b), &out), 0) << out;
  EXPECT_NE(out.find("combined 2 logs of one vehicle"), std::string::npos) << out;
  EXPECT_NE(out.find("from " + b), std::string::npos) << out;
  std::ifstream in(d / "out" / "f1-combined.json");
  ASSERT_TRUE(in.good());
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["combined_inputs"], (nlohmann::json{a, b}));
  ASSERT_EQ(j["calibrations"].size(), 1u);
  EXPECT_EQ(j["calibrations"][0]["combined"].size(), 2u);
  EXPECT_EQ(j["calibrations"][0]["undetermined"].size(), 0u);
  EXPECT_EQ(j["calibrations"][0]["combined"][1]["input"], b);
  EXPECT_TRUE(fs::exists(d / "out" / "f1-combined.param"));
  // Once: no per-input JSON or export.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d / "out")) files += 1, (void)e;
  EXPECT_EQ(files, 2u);
}

TEST(CliCombine, OneInputAndListAreUsageErrors) {
  const fs::path d = fresh("combine_usage");
  const std::string a = write_flight(d, "f1.bin", flight(3, false));
  std::string out;
  EXPECT_EQ(batch("--combine " + a, &out), 2);
  EXPECT_NE(out.find("two or more"), std::string::npos) << out;
  EXPECT_EQ(batch("--combine --list " + a + " " + a, &out), 2);
  EXPECT_NE(out.find("--list"), std::string::npos) << out;
}

// Hostile: the second log is of another vehicle (its compass has another device id): exit 1,
// the file and both ids named, no JSON and no export written.
TEST(CliCombine, AnotherVehicleIsRefusedAndNothingIsWritten) {
  const fs::path d = fresh("combine_hostile");
  sim::FlightSpec other = flight(5, true);
  other.mag_device_id = 655370;
  const std::string a = write_flight(d, "f1.bin", flight(4, false)), b = write_flight(d, "other.bin", other);
  std::string out;
  EXPECT_EQ(batch(fmt::format("--combine --sensors mag --json {}/r.json --export px4 {} {}", d.string(), a, b), &out), 1);
  EXPECT_NE(out.find(b), std::string::npos) << out;
  EXPECT_NE(out.find("655370"), std::string::npos) << out;
  EXPECT_NE(out.find("97539"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d / "r.json"));
  EXPECT_FALSE(fs::exists(d / "f1-combined.params"));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(d)) files += 1, (void)e;
  EXPECT_EQ(files, 2u) << "only the two inputs";
}

}  // namespace
}  // namespace imucal

// Stage position and date: the median GPS fix (robust to a jump), the date from --date, else
// the fixes' UTC time, else today; the WMM field there as the targets unless given; a date with
// nowhere to use it is warned about.
#include <gtest/gtest.h>

#include <filesystem>

#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

GeoFix fix(double lat, double lon, double alt) { return GeoFix{0, lat, lon, alt, 3, "GPS"}; }

TEST(PositionStage, MedianFixGivesTheFieldAndTargets) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  for (int i = 0; i < 9; ++i) run.recording.fixes.push_back(fix(-35.36 + 1e-5 * i, 149.16, 580 + i));
  run.recording.fixes.push_back(fix(10.0, 20.0, 0));  // one jump far away; the upper median of ten is taken
  run.options.position_year = 2015.5;
  ASSERT_TRUE(stages::position_and_date(run));
  ASSERT_TRUE(run.result.position && run.result.field);
  EXPECT_NEAR(run.result.position->lat_deg, -35.36 + 5e-5, 1e-9);
  EXPECT_NEAR(run.result.position->alt_m, 584, 1e-9);
  auto truth = expected_field(GeoPosition{-35.36 + 5e-5, 149.16, 584, 2015.5, "test"});
  ASSERT_TRUE(truth);
  EXPECT_NEAR(run.result.field->F_nT, truth->F_nT, 1e-6);
  EXPECT_NEAR(*run.options.mag.field_gauss, truth->F_nT * 1e-5, 1e-12);
  EXPECT_NEAR(run.options.accel.gravity_mps2, truth->g_mps2, 1e-12);
  bool warned = false;
  for (const auto& w : run.result.warnings) warned |= w.find("GPS jumps: 1 of 10") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(PositionStage, GivenTargetsWinAndADateAloneIsWarnedAbout) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  run.options.position = GeoPosition{47.4, 8.5, 400, 2024.0, "user"};
  run.options.gravity_given = true;
  run.options.accel.gravity_mps2 = 9.8;
  ASSERT_TRUE(stages::position_and_date(run));
  EXPECT_EQ(run.options.accel.gravity_mps2, 9.8);
  EXPECT_TRUE(run.options.mag.field_gauss.has_value());
  PipelineRun none = run_of(reg, {});
  none.options.position_year = 2020;
  ASSERT_TRUE(stages::position_and_date(none));
  EXPECT_FALSE(none.result.field);
  ASSERT_EQ(none.result.warnings.size(), 1u);
  EXPECT_NE(none.result.warnings[0].find("--date is unused"), std::string::npos);
}

GeoFix timed_fix(std::int64_t utc_us) {
  GeoFix f = fix(-35.36, 149.16, 580);
  f.utc_us = utc_us;
  return f;
}

TEST(PositionStage, TheDateIsTheMedianGpsTime) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  const std::int64_t t0 = 1448149465400000;  // 2015-11-21T23:44:25.4Z
  run.recording.fixes = {timed_fix(0), timed_fix(t0), timed_fix(t0 + 60000000), timed_fix(t0 + 120000000)};
  ASSERT_TRUE(stages::position_and_date(run));
  ASSERT_TRUE(run.result.field && run.result.position);
  EXPECT_EQ(run.result.field->date, "2015-11-21");
  EXPECT_NEAR(run.result.field->year, year_from_utc_us(t0 + 60000000), 1e-12);
  EXPECT_EQ(run.result.field->date_source, "gps:GPS");
  auto truth = expected_field(GeoPosition{-35.36, 149.16, 580, year_from_utc_us(t0 + 60000000), "test"});
  ASSERT_TRUE(truth);
  EXPECT_EQ(run.result.field->model, truth->model);
  if (std::filesystem::exists(std::string(IMUCAL_SHARED_DATA) + "/wmm/WMM2015v2.COF")) {
    EXPECT_EQ(run.result.field->model, "wmm2015v2");
  }
  EXPECT_NEAR(run.result.field->F_nT, truth->F_nT, 1e-6);
}

TEST(PositionStage, DateGivenWinsOverTheGpsTimeAndSaysSo) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  run.recording.fixes = {timed_fix(1448149465400000)};
  run.options.position_year = 2021.2;
  ASSERT_TRUE(stages::position_and_date(run));
  ASSERT_TRUE(run.result.field);
  EXPECT_EQ(run.result.field->date_source, "user");
  EXPECT_NEAR(run.result.field->year, 2021.2, 1e-12);
  bool said = false;
  for (const auto& w : run.result.warnings) said |= w.find("not the log's GPS date 2015-11-21") != std::string::npos;
  EXPECT_TRUE(said);
  // A position given without a date takes the log's GPS time; without one either, today.
  PipelineRun user = run_of(reg, {});
  user.recording.fixes = {timed_fix(1448149465400000)};
  user.options.position = GeoPosition{47.4, 8.5, 400, 0, "user"};
  ASSERT_TRUE(stages::position_and_date(user));
  EXPECT_EQ(user.result.field->date, "2015-11-21");
  PipelineRun untimed = run_of(reg, {});
  untimed.recording.fixes = {fix(-35.36, 149.16, 580)};
  ASSERT_TRUE(stages::position_and_date(untimed));
  EXPECT_EQ(untimed.result.field->date_source, "today");
  EXPECT_NEAR(untimed.result.field->year, year_now(), 0.01);
}

TEST(PositionStage, HighResolutionModelIsAnOption) {
  Registry reg = Registry::with_builtins();
  PipelineRun run = run_of(reg, {});
  run.options.position = GeoPosition{47.4, 8.5, 400, 2026.5, "user"};
  run.options.field_model = FieldModel::kWmmHr;
  ASSERT_TRUE(stages::position_and_date(run));
  auto truth = expected_field(GeoPosition{47.4, 8.5, 400, 2026.5, "user"}, FieldModel::kWmmHr);
  ASSERT_TRUE(truth);
  EXPECT_EQ(run.result.field->model, truth->model);  // wmmhr2025, or wmm2025 with a warning when not installed
  if (std::filesystem::exists(std::string(IMUCAL_SHARED_DATA) + "/wmm/WMMHR2025.COF")) {
    EXPECT_EQ(run.result.field->model, "wmmhr2025");
  }
  EXPECT_NEAR(run.result.field->F_nT, truth->F_nT, 1e-6);
}

}  // namespace
}  // namespace imucal::test

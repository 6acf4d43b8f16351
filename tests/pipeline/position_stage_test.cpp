// Stage position and date: the median GPS fix (robust to a jump), the WMM field there as the
// targets unless given; a date with nowhere to use it is warned about.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace imucal::test

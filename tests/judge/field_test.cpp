// WMM through GeographicLib: the committed model files are exactly what the converter makes
// of NOAA's file, and the model answers (NOAA's own test values are checked against an
// independent implementation in tests/python/test_field.py).
#include <gtest/gtest.h>

#include <filesystem>

#include "imucal/imucal.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

TEST(Wmm, ConverterReproducesTheCommittedFiles) {
  const std::string cof = std::string(IMUCAL_SHARED_DATA) + "/wmm/WMM2025.COF";
  if (!std::filesystem::exists(cof)) GTEST_SKIP() << cof << " is absent: the conversion test needs ../shared/data";
  std::string wmm, bin;
  ASSERT_TRUE(convert_wmm_cof(test::read_text(cof), "wmm2025", &wmm, &bin));
  EXPECT_EQ(bin.size(), 2728u);  // 8 + 2·(8 + 8·(91 + 78)), GeographicLib's .cof layout
  EXPECT_EQ(bin, test::read_text(std::string(IMUCAL_SOURCE_DIR) + "/data/magnetic/wmm2025.wmm.cof"));
  EXPECT_EQ(wmm, test::read_text(std::string(IMUCAL_SOURCE_DIR) + "/data/magnetic/wmm2025.wmm"));
  EXPECT_EQ(bin.substr(0, 8), "WMM2025A");
}

TEST(Wmm, ConverterRefusesDamagedInput) {
  std::string wmm, bin;
  EXPECT_FALSE(convert_wmm_cof("", "x", &wmm, &bin));
  EXPECT_FALSE(convert_wmm_cof("2025.0 WMM-2025 11/13/2024\n1 0 -29351.8 0.0 12.0 0.0\n9999\n", "x", &wmm, &bin));
}

TEST(Wmm, FieldAndGravityAtAPosition) {
  GeoPosition p{47.397, 8.545, 500, 2026.5, "user"};
  auto f = expected_field(p);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_NEAR(f->F_nT, std::sqrt(f->X_nT * f->X_nT + f->Y_nT * f->Y_nT + f->Z_nT * f->Z_nT), 1e-6);
  EXPECT_NEAR(f->H_nT, std::hypot(f->X_nT, f->Y_nT), 1e-6);
  EXPECT_NEAR(f->I_deg, std::atan2(f->Z_nT, f->H_nT) * 180 / M_PI, 1e-9);
  EXPECT_GT(f->F_nT, 40000);
  EXPECT_LT(f->F_nT, 55000);
  // Normal gravity rises from equator to pole and falls with height.
  auto eq = expected_field({0, 0, 0, 2026.5, ""}), pole = expected_field({90, 0, 0, 2026.5, ""});
  auto high = expected_field({0, 0, 10000, 2026.5, ""});
  EXPECT_NEAR(eq->g_mps2, 9.7803253359, 1e-8);  // WGS84 equatorial normal gravity
  EXPECT_NEAR(pole->g_mps2, 9.8321849378, 1e-8);
  EXPECT_LT(high->g_mps2, eq->g_mps2);
  EXPECT_TRUE(f->warnings.empty());
}

TEST(Wmm, BadPositionsDatesAndMissingModelsAreExplained) {
  auto lat = expected_field({91, 0, 0, 2026, ""});
  ASSERT_FALSE(lat);
  EXPECT_NE(lat.error().message.find("latitude"), std::string::npos);
  EXPECT_FALSE(expected_field({0, 400, 0, 2026, ""}));
  EXPECT_FALSE(expected_field({0, 0, 1e7, 2026, ""}));
  auto old = expected_field({0, 0, 0, 2031.5, ""});
  ASSERT_TRUE(old);
  ASSERT_EQ(old->warnings.size(), 1u);
  EXPECT_NE(old->warnings[0].find("outside wmm2025's validity"), std::string::npos);
  auto missing = expected_field({0, 0, 0, 2026, ""}, FieldModel::kWmm, "/nonexistent");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("IMUCAL_MAGNETIC_PATH"), std::string::npos);
  EXPECT_FALSE(parse_year("2026-02-30"));
  EXPECT_NEAR(*parse_year("2026-07-02"), 2026.5, 0.002);
  EXPECT_NEAR(*parse_year("2027.25"), 2027.25, 1e-12);
}

}  // namespace
}  // namespace imucal

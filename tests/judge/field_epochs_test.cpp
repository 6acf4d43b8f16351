// The WMM epoch follows the date: NOAA's validity spans (2010.0-2015.0 WMM2010, ... 2025.0-2030.0
// WMM2025) at their boundaries, WMMHR only within 2025-2030, a warning outside 2010-2030 and a
// clear fallback when an epoch is not installed. The field values of every epoch are checked
// against an independent implementation in tests/python/test_field_epochs.py.
#include <gtest/gtest.h>

#include <filesystem>

#include "imucal/imucal.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

std::string wmm_cof(const std::string& file) { return std::string(IMUCAL_SHARED_DATA) + "/wmm/" + file; }

bool has(const std::vector<std::string>& warnings, const std::string& part) {
  for (const auto& w : warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

TEST(WmmEpochs, ModelFollowsTheDateAtEachBoundary) {
  const std::vector<std::pair<double, std::string>> cases{
      {2005.0, "wmm2010"},   {2009.999, "wmm2010"}, {2010.0, "wmm2010"},   {2014.999, "wmm2010"}, {2015.0, "wmm2015v2"},
      {2019.999, "wmm2015v2"}, {2020.0, "wmm2020"},  {2024.999, "wmm2020"}, {2025.0, "wmm2025"},  {2029.999, "wmm2025"},
      {2030.0, "wmm2025"},   {2035.0, "wmm2025"}};
  for (const auto& [year, name] : cases) EXPECT_EQ(model_for_year(year, FieldModel::kWmm).name, name) << year;
  const ModelEpoch e = model_for_year(2017.3, FieldModel::kWmm);
  EXPECT_EQ(e.from_year, 2015.0);
  EXPECT_EQ(e.to_year, 2020.0);
}

TEST(WmmEpochs, HighResolutionOnlyWithinItsValidity) {
  EXPECT_EQ(model_for_year(2025.0, FieldModel::kWmmHr).name, "wmmhr2025");
  EXPECT_EQ(model_for_year(2030.0, FieldModel::kWmmHr).name, "wmmhr2025");
  EXPECT_EQ(model_for_year(2024.999, FieldModel::kWmmHr).name, "wmm2020");
  EXPECT_EQ(model_for_year(2030.01, FieldModel::kWmmHr).name, "wmm2025");
  auto c = choose_field_model(2015.9, FieldModel::kWmmHr);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(has(c->warnings, "wmmhr2025 covers 2025.0-2030.0 only")) << ::testing::PrintToString(c->warnings);
  EXPECT_TRUE(field_model_from_string("wmmhr") && *field_model_from_string("wmmhr") == FieldModel::kWmmHr);
  auto bad = field_model_from_string("igrf");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("'igrf'"), std::string::npos);
}

TEST(WmmEpochs, DatesOutside2010To2030Warn) {
  for (double year : {2009.5, 2031.0}) {
    auto f = expected_field({10, 10, 0, year, ""});
    ASSERT_TRUE(f) << f.error().message;
    EXPECT_TRUE(has(f->warnings, "the WMM epochs cover 2010.0-2030.0")) << year << ::testing::PrintToString(f->warnings);
  }
  for (double year : {2010.0, 2017.5, 2030.0}) {
    const ModelEpoch e = model_for_year(year, FieldModel::kWmm);
    auto f = expected_field_of_model({10, 10, 0, year, ""}, e.name);
    if (!f) continue;  // that epoch is not installed (no ../shared/data at build time)
    EXPECT_FALSE(has(f->warnings, "outside")) << year;
  }
}

TEST(WmmEpochs, AnEpochNotInstalledFallsBackToTheBundledModelAndSaysSo) {
  const std::string bundled = std::string(IMUCAL_SOURCE_DIR) + "/data/magnetic";
  auto f = expected_field({-35.36, 149.17, 590, 2015.89, ""}, FieldModel::kWmm, bundled);
  ASSERT_TRUE(f) << f.error().message;
  EXPECT_EQ(f->model, "wmm2025");
  EXPECT_TRUE(has(f->warnings, "wmm2015v2 (the model for 2015-11-21) is not installed")) << ::testing::PrintToString(f->warnings);
  EXPECT_TRUE(has(f->warnings, "outside wmm2025's validity"));
  auto hr = expected_field({-35.36, 149.17, 590, 2026.5, ""}, FieldModel::kWmmHr, bundled);
  ASSERT_TRUE(hr);
  EXPECT_EQ(hr->model, "wmm2025");
  EXPECT_TRUE(has(hr->warnings, "wmmhr2025 (the model for 2026-07-02) is not installed"));
  auto none = expected_field({0, 0, 0, 2026, ""}, FieldModel::kWmm, "/nonexistent");
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("IMUCAL_MAGNETIC_PATH"), std::string::npos);
}

TEST(WmmEpochs, TheBuildConvertedEveryEpoch) {
  if (!std::filesystem::exists(wmm_cof("WMM2010.COF")))
    GTEST_SKIP() << wmm_cof("") << " is absent: the other epochs are converted only when ../shared/data is beside the clone";
  for (const auto& [file, name, year] : std::vector<std::tuple<std::string, std::string, double>>{
           {"WMM2010.COF", "wmm2010", 2012.0}, {"WMM2015v2.COF", "wmm2015v2", 2017.0}, {"WMM2020.COF", "wmm2020", 2022.0},
           {"WMMHR2025.COF", "wmmhr2025", 2027.0}}) {
    auto c = choose_field_model(year, name == "wmmhr2025" ? FieldModel::kWmmHr : FieldModel::kWmm);
    ASSERT_TRUE(c) << c.error().message;
    EXPECT_EQ(c->epoch.name, name);
    EXPECT_TRUE(c->warnings.empty()) << ::testing::PrintToString(c->warnings);
    // What the build installed is what the converter makes of NOAA's file.
    std::string wmm, bin;
    ASSERT_TRUE(convert_wmm_cof(test::read_text(wmm_cof(file)), name, &wmm, &bin));
    EXPECT_EQ(bin, test::read_text(c->dir + "/" + name + ".wmm.cof")) << name;
    EXPECT_EQ(wmm, test::read_text(c->dir + "/" + name + ".wmm")) << name;
  }
}

TEST(WmmEpochs, HighResolutionFileHasGeographicLibsLayout) {
  if (!std::filesystem::exists(wmm_cof("WMMHR2025.COF"))) GTEST_SKIP() << wmm_cof("WMMHR2025.COF") << " is absent (needs ../shared/data)";
  std::string wmm, bin;
  auto r = convert_wmm_cof(test::read_text(wmm_cof("WMMHR2025.COF")), "wmmhr2025", &wmm, &bin);
  ASSERT_TRUE(r) << r.error().message;
  // ID, then per set: N, M (int32) and C (n >= m), S (m >= 1) as doubles. Main field to degree 133,
  // secular variation to 15 (NOAA's WMMHR report).
  auto set_bytes = [](std::size_t n) { return 8 + 8 * ((n + 1) * (n + 2) / 2 + n * (n + 1) / 2); };
  EXPECT_EQ(bin.size(), 8 + set_bytes(133) + set_bytes(15));
  EXPECT_EQ(bin.substr(0, 8), "WMMHR20A");
  EXPECT_NE(wmm.find("Description World Magnetic Model High Resolution 2025"), std::string::npos);
  EXPECT_NE(wmm.find("MaxTime 2030"), std::string::npos);
}

TEST(WmmEpochs, ConverterRefusesRepeatedAndMissingRows) {
  std::string wmm, bin;
  const std::string head = "2025.0 WMM-2025 11/13/2024\n";
  auto twice = convert_wmm_cof(head + "1 0 -29351.8 0.0 12.0 0.0\n1 0 -29351.8 0.0 12.0 0.0\n1 1 1 1 1 1\n9999\n", "x", &wmm, &bin);
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().message.find("line 3"), std::string::npos);
  auto short_rows = convert_wmm_cof(head + "1 0 1 0 0 0\n1 1 1 1 1 1\n2 0 1 0 0 0\n9999\n", "x", &wmm, &bin);
  ASSERT_FALSE(short_rows);
  EXPECT_NE(short_rows.error().message.find("expected 5 coefficient rows for degree 2, got 3"), std::string::npos);
  auto big = convert_wmm_cof(head + "134 0 1 0 0 0\n9999\n", "x", &wmm, &bin);
  ASSERT_FALSE(big);
  EXPECT_NE(big.error().message.find("line 2"), std::string::npos);
}

}  // namespace
}  // namespace imucal

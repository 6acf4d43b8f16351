// calibrate_input: the stages in order give imucal-batch's result. The same file through
// imucal-batch --json, the C API and the stages run one by one here gives the same M and b,
// and the C API's options by name mean what their names say.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "imucal/imucal.h"
#include "pipeline_fixture.hpp"

namespace imucal::test {
namespace {

using Json = nlohmann::json;

// M and b of each calibration in a result document, by sensor name.
std::map<std::string, std::vector<double>> affines(const Json& doc) {
  std::map<std::string, std::vector<double>> out;
  for (const Json& c : doc.at("calibrations")) {
    std::vector<double> v;
    for (const Json& row : c.at("M")) for (const Json& x : row) v.push_back(x.get<double>());
    for (const Json& x : c.at("b")) v.push_back(x.get<double>());
    out[c.at("sensor").get<std::string>() + std::to_string(c.at("instance").get<int>())] = v;
  }
  return out;
}

void expect_same(const std::map<std::string, std::vector<double>>& a, const std::map<std::string, std::vector<double>>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [k, v] : a) {
    ASSERT_TRUE(b.count(k)) << k;
    for (std::size_t i = 0; i < v.size(); ++i) EXPECT_NEAR(v[i], b.at(k)[i], 1e-12 * (1 + std::abs(v[i]))) << k << "[" << i << "]";
  }
}

TEST(CalibrateInput, StagesBatchAndCApiAgree) {
  const std::string path = write_csv("calibrate_input.csv", course_session(sim::example_truth(), 11));
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.position = GeoPosition{-35.3, 149.1, 600, 2020.5, "user"};
  auto r = calibrate_input(reg, path, o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->calibrations.size(), 2u);
  ASSERT_TRUE(r->dip && r->field);
  for (const SensorResult& s : r->calibrations) EXPECT_TRUE(s.quality);
  const auto from_library = affines(Json::parse(to_json(*r)));

  // The stages by hand.
  PipelineRun run;
  run.registry = &reg;
  run.options = o;
  ASSERT_TRUE(stages::read(run, path));
  ASSERT_TRUE(stages::position_and_date(run));
  stages::select_streams(run);
  stages::decalibrate(run);
  stages::feature_points(run);
  stages::fit(run);
  stages::dip(run);
  stages::judge(run);
  expect_same(from_library, affines(Json::parse(to_json(stages::result(run)))));

  // imucal-batch.
  const std::string json_path = tmp_path("calibrate_input.json");
  std::string out;
  ASSERT_EQ(test::run(std::string(IMUCAL_BATCH_EXE) + " --lat -35.3 --lon 149.1 --alt-m 600 --date 2020.5 --json " + json_path + " " + path, &out), 0) << out;
  expect_same(from_library, affines(Json::parse(read_text(json_path))));

  // The C API, options by name.
  char* json = nullptr;
  char* error = nullptr;
  ASSERT_EQ(imucal_calibrate_file(path.c_str(), R"({"lat_deg": -35.3, "lon_deg": 149.1, "alt_m": 600, "date": "2020.5"})", &json, &error), 0)
      << (error ? error : "");
  const Json doc = Json::parse(json);
  imucal_string_free(json);
  expect_same(from_library, affines(doc));
  EXPECT_EQ(doc.at("calibrations")[1].at("quality").at("inclination_source"), "wmm");
}

TEST(CalibrateInput, CApiOptionsAreChecked) {
  const std::string path = write_csv("calibrate_input_opts.csv", course_session(sim::example_truth(), 12));
  char* json = nullptr;
  char* error = nullptr;
  EXPECT_NE(imucal_calibrate_file(path.c_str(), R"({"lat": 1})", &json, &error), 0);
  ASSERT_NE(error, nullptr);
  EXPECT_NE(std::string(error).find("option lat: unknown"), std::string::npos) << error;
  imucal_string_free(error);
  error = nullptr;
  EXPECT_NE(imucal_calibrate_file(path.c_str(), R"({"lat_deg": 95, "lon_deg": 0})", &json, &error), 0);
  imucal_string_free(error);
  error = nullptr;
  ASSERT_EQ(imucal_calibrate_file(path.c_str(), R"({"sensors": ["mag"], "mag_model": "diag_k"})", &json, &error), 0) << error;
  const Json doc = Json::parse(json);
  imucal_string_free(json);
  ASSERT_EQ(doc.at("calibrations").size(), 1u);
  EXPECT_EQ(doc.at("calibrations")[0].at("sensor"), "mag");
  EXPECT_EQ(doc.at("calibrations")[0].at("model"), "diag_k");
}

TEST(CalibrateInput, FatalInputIsAnError) {
  Registry reg = Registry::with_builtins();
  write_text(tmp_path("calibrate_input_bad.bin"), std::string("\x01\x02\x03 not a log", 14));
  auto r = calibrate_input(reg, tmp_path("calibrate_input_bad.bin"), {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("calibrate_input_bad.bin"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace imucal::test

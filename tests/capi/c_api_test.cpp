// The C API (imucal/imucal.h) as a C host uses it: synthetic data with known calibrations are
// recovered through it, and bad arguments (NULL handles, calls out of order, out-of-range input)
// come back as status codes with messages, never as crashes.
#include "imucal/imucal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "imucal/imucal.hpp"

namespace {

struct CString {
  char* p = nullptr;
  ~CString() { imucal_string_free(p); }
  std::string str() const { return p != nullptr ? p : ""; }
};

// Unit vectors spread over the sphere (Fibonacci lattice), so every model is determined.
std::vector<imucal::Vec3> sphere(int n) {
  std::vector<imucal::Vec3> u;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z);
    u.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return u;
}

// raw such that M·(raw + b) = scale·u, plus noise.
std::vector<double> raw_from(const std::vector<imucal::Vec3>& u, double scale, const imucal::Mat3& M,
                             const imucal::Vec3& b, double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  std::vector<double> xyz;
  for (const auto& d : u) {
    const imucal::Vec3 raw = M.inverse() * (scale * d) - b;
    for (int i = 0; i < 3; ++i) xyz.push_back(raw(i) + n(rng));
  }
  return xyz;
}

TEST(CApi, MagnetometerCalibrationRecoversTheTruth) {
  imucal::Mat3 M;
  M << 1.08, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.02;  // symmetric: the ellipsoid model's form
  const imucal::Vec3 b(0.12, -0.07, 0.2);
  const double field_gauss = 0.48;
  const auto xyz = raw_from(sphere(600), field_gauss, M, b, 1e-4, 1);
  imucal_result* r = nullptr;
  CString err;
  ASSERT_EQ(imucal_calibrate_mag(xyz.data(), xyz.size() / 3, field_gauss, nullptr, &r, &err.p), IMUCAL_OK) << err.str();
  double Mo[9], bo[3], before = 0, after = 0;
  imucal_result_affine(r, Mo, bo);
  imucal_result_residuals(r, &before, &after);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(bo[i], b(i), 1e-4);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(Mo[3 * i + j], M(i, j), 1e-3);
  }
  EXPECT_GT(before, 0.01);
  EXPECT_LT(after, 3e-4);
  CString json;
  json.p = imucal_result_json(r);
  EXPECT_NE(json.str().find("\"ellipsoid\""), std::string::npos);
  imucal_result_free(r);
}

TEST(CApi, AccelerometerPointsRecoverScalesAndBiases) {
  imucal::Mat3 K = imucal::Vec3(1.02, 0.985, 1.01).asDiagonal();
  const imucal::Vec3 b(0.15, -0.2, 0.3);
  const auto xyz = raw_from(sphere(14), 9.80665, K, b, 0.0, 2);
  imucal_result* r = nullptr;
  CString err;
  ASSERT_EQ(imucal_calibrate_accel_points(xyz.data(), xyz.size() / 3, 0, "diag_k", &r, &err.p), IMUCAL_OK) << err.str();
  double Mo[9], bo[3];
  imucal_result_affine(r, Mo, bo);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(Mo[4 * i], K(i, i), 1e-6);
    EXPECT_NEAR(bo[i], b(i), 1e-6);
  }
  imucal_result_free(r);
}

TEST(CApi, TooFewPointsIsAnInsufficientDataError) {
  const auto xyz = raw_from(sphere(4), 9.80665, imucal::Mat3::Identity(), imucal::Vec3::Zero(), 0.0, 3);
  imucal_result* r = nullptr;
  CString err;
  const int st = imucal_calibrate_accel_points(xyz.data(), 4, 0, nullptr, &r, &err.p);
  EXPECT_EQ(st, IMUCAL_INSUFFICIENT_DATA);
  EXPECT_EQ(r, nullptr);
  EXPECT_NE(err.str().find("orientations"), std::string::npos) << err.str();
  EXPECT_STREQ(imucal_status_string(st), "insufficient_data");
}

TEST(CApi, UnknownModelNamesTheKnownOnes) {
  const auto xyz = raw_from(sphere(50), 0.5, imucal::Mat3::Identity(), imucal::Vec3::Zero(), 0.0, 4);
  imucal_result* r = nullptr;
  CString err;
  EXPECT_EQ(imucal_calibrate_mag(xyz.data(), 50, 0.5, "spherical", &r, &err.p), IMUCAL_NOT_FOUND);
  EXPECT_NE(err.str().find("ellipsoid"), std::string::npos) << err.str();
}

TEST(CApi, ExpectedFieldIsConsistentAndRefusesBadPositions) {
  imucal_field f{};
  CString err;
  ASSERT_EQ(imucal_expected_field(47.397, 8.545, 500, 2026.5, &f, &err.p), IMUCAL_OK) << err.str();
  // The components' identities, independent of the model.
  EXPECT_NEAR(f.F_nT, std::sqrt(f.X_nT * f.X_nT + f.Y_nT * f.Y_nT + f.Z_nT * f.Z_nT), 1e-6 * f.F_nT);
  EXPECT_NEAR(f.H_nT, std::hypot(f.X_nT, f.Y_nT), 1e-6 * f.F_nT);
  EXPECT_NEAR(f.I_deg, std::atan2(f.Z_nT, f.H_nT) * 180 / M_PI, 1e-6);
  EXPECT_NEAR(f.D_deg, std::atan2(f.Y_nT, f.X_nT) * 180 / M_PI, 1e-6);
  EXPECT_GT(f.F_nT, 20000);
  EXPECT_LT(f.F_nT, 70000);
  EXPECT_NEAR(f.g_mps2, 9.806, 0.01);
  CString bad;
  EXPECT_NE(imucal_expected_field(95, 0, 0, 2026.5, &f, &bad.p), IMUCAL_OK);
  EXPECT_NE(bad.str().find("latitude"), std::string::npos) << bad.str();
  EXPECT_EQ(imucal_expected_field(47, 8, 0, 2026.5, nullptr, nullptr), IMUCAL_INVALID_ARGUMENT);
}

TEST(CApi, NullHandlesAreRefusedNotDereferenced) {
  size_t n = 99;
  EXPECT_EQ(imucal_session_poll(nullptr, 0, &n), nullptr);
  EXPECT_EQ(n, 0u);
  n = 99;
  EXPECT_EQ(imucal_session_recording(nullptr, &n), nullptr);
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(imucal_session_snapshot_json(nullptr), nullptr);
  EXPECT_EQ(imucal_session_finish_json(nullptr), nullptr);
  imucal_session_feed(nullptr, nullptr, 0, 0);
  imucal_session_link(nullptr, 1, nullptr, 0);
  imucal_session_set_phase(nullptr, 2);
  imucal_session_accept(nullptr);
  imucal_session_discard_last(nullptr);
  imucal_session_free(nullptr);
  imucal_snapshot snap;
  imucal_session_snapshot(nullptr, &snap);
  char* text = nullptr;
  CString err;
  EXPECT_EQ(imucal_session_export(nullptr, "px4", &text, &err.p), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(imucal_session_backup(nullptr, &text, nullptr), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(imucal_session_write(nullptr, nullptr), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(text, nullptr);
  EXPECT_EQ(imucal_session_new(nullptr, nullptr, nullptr), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(imucal_result_json(nullptr), nullptr);
  double M[9], b[3];
  imucal_result_affine(nullptr, M, b);
  imucal_result_residuals(nullptr, nullptr, nullptr);
  EXPECT_STREQ(imucal_status_string(-1), "unknown");
}

TEST(CApi, SessionGreetsAndRefusesCallsOutOfOrder) {
  imucal_session_options o;
  imucal_session_options_init(&o);
  imucal_session* s = nullptr;
  CString err;
  ASSERT_EQ(imucal_session_new(&o, &s, &err.p), IMUCAL_OK) << err.str();
  const unsigned char garbage[] = {0x00, 0xFD, 0x03, 0x55, 0xAA, 0xFE};
  imucal_session_feed(s, garbage, sizeof garbage, 1'000'000);
  size_t n = 0;
  const unsigned char* out = imucal_session_poll(s, 1'100'000, &n);
  ASSERT_GT(n, 0u);  // a live session sends the ground station's heartbeat from the start
  EXPECT_TRUE(out[0] == 0xFD || out[0] == 0xFE);
  imucal_snapshot snap;
  imucal_session_snapshot(s, &snap);
  EXPECT_EQ(snap.phase, 0);
  EXPECT_EQ(snap.firmware, 0);
  char* text = nullptr;
  CString e1, e2, e3;
  EXPECT_EQ(imucal_session_export(s, "px4", &text, &e1.p), IMUCAL_INVALID_ARGUMENT);
  EXPECT_NE(e1.str().find("imucal_session_finish_json"), std::string::npos) << e1.str();
  EXPECT_EQ(imucal_session_backup(s, &text, &e2.p), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(imucal_session_write(s, &e3.p), IMUCAL_INVALID_ARGUMENT);
  EXPECT_EQ(text, nullptr);
  CString json;
  json.p = imucal_session_snapshot_json(s);
  EXPECT_NE(json.str().find("\"phase\""), std::string::npos);
  imucal_session_free(s);

  o.accel_model = "no_such_model";
  CString bad;
  EXPECT_EQ(imucal_session_new(&o, &s, &bad.p), IMUCAL_NOT_FOUND);
  EXPECT_NE(bad.str().find("diag_k"), std::string::npos) << bad.str();
}

}  // namespace

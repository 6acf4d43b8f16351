// libFuzzer target: the calibration pipeline after the readers (hold detection, feature points,
// models, solvers, quality, JSON and HTML) over arbitrary sample values. Input: byte 0 chooses
// models, solver and whether int16 -32768 means NaN; byte 1 the rate (20–274 Hz, low 7 bits)
// and a robust loss (high bit); then records of 9 int16 (accel mm/s², gyro mrad/s, mag
// 0.1 mgauss). Any crash, hang or sanitizer report is a finding; a failed fit is an answer.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

#include "fuzz_support.hpp"
#include "imucal/imucal.hpp"

namespace {

constexpr std::size_t kRecordBytes = 18;

double component(const std::uint8_t* p, double scale, bool nan_sentinel) {
  std::int16_t v;
  std::memcpy(&v, p, 2);
  if (nan_sentinel && v == std::numeric_limits<std::int16_t>::min()) return std::nan("");
  return v * scale;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const imucal::Registry reg = imucal::Registry::with_builtins();
  if (size < 2) return 0;
  const std::uint8_t flags = data[0];
  const double rate_hz = 20.0 + 2.0 * (data[1] & 0x7F);
  const bool nan = flags & 0x80;
  std::vector<imucal::Sample> accel, gyro, mag;
  for (std::size_t off = 2, k = 0; off + kRecordBytes <= size; off += kRecordBytes, ++k) {
    const auto t_us = static_cast<std::int64_t>(std::llround(static_cast<double>(k) * 1e6 / rate_hz));
    auto vec = [&](int i, double scale) {
      return imucal::Vec3(component(data + off + 6 * i, scale, nan), component(data + off + 6 * i + 2, scale, nan),
                          component(data + off + 6 * i + 4, scale, nan));
    };
    accel.push_back({t_us, {imucal::SensorKind::kAccel, 0}, vec(0, 1e-3)});
    gyro.push_back({t_us, {imucal::SensorKind::kGyro, 0}, vec(1, 1e-3)});
    mag.push_back({t_us, {imucal::SensorKind::kMag, 0}, vec(2, 1e-4)});
  }
  static const char* accel_models[] = {"diag_k", "misalign"};
  static const char* mag_models[] = {"ellipsoid", "diag_k", "misalign", "ellipsoid"};
  static const char* solvers[] = {"ceres_lm", "course_lm"};
  imucal::InputResult result;
  result.input = "fuzz";
  result.format = "fuzz";
  imucal::SolverOptions so;
  so.max_iterations = imucal::fuzz::kMaxIterations;
  so.robust = (data[1] & 0x80) ? imucal::RobustLoss::kHuber : imucal::RobustLoss::kNone;
  imucal::AccelTaskOptions ao;
  ao.solver_options = so;
  ao.model = accel_models[flags & 1];
  ao.solver = solvers[(flags >> 1) & 1];
  auto a = imucal::calibrate_accel(reg, accel, (flags & 0x40) ? std::span<const imucal::Sample>() : gyro, ao);
  imucal::MagTaskOptions mo;
  mo.solver_options = so;
  mo.model = mag_models[(flags >> 2) & 3];
  mo.solver = mo.model == "ellipsoid" && (flags & 0x10) ? "ellipsoid_lsq" : "ceres_lm";
  if (flags & 0x20) mo.field_gauss = 0.5;
  auto m = imucal::calibrate_mag(reg, mag, mo);
  if (std::getenv("IMUCAL_FUZZ_VERBOSE"))  // to see that the seeds reach the fits
    std::fprintf(stderr, "accel: %s\nmag: %s\n", a ? a->brief().c_str() : a.error().message.c_str(),
                 m ? m->brief().c_str() : m.error().message.c_str());
  if (a) result.calibrations.push_back(std::move(*a));
  if (m) result.calibrations.push_back(std::move(*m));
  (void)imucal::to_json(result);
  (void)imucal::html_report(result);
  return 0;
}

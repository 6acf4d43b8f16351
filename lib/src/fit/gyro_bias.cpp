// The gyroscope's bias from still holds alone (the live session's part of the gyro): each hold's
// mean rate, the bias their mean, and its sigma from how much the holds disagree (drift and
// sway count, not only white noise).

#include <cmath>
#include <fmt/format.h>

#include "imucal/gyro_calibrate.hpp"

namespace imucal {

namespace {

constexpr std::size_t kMinHoldSamples = 10;

// Mean of the samples in [t_begin_us, t_end_us]; nullopt with too few.
std::optional<Vec3> hold_mean(std::span<const Sample> gyro, std::int64_t t_begin_us, std::int64_t t_end_us, const FirmwareCalibration* undo) {
  auto lo = std::lower_bound(gyro.begin(), gyro.end(), t_begin_us, [](const Sample& s, std::int64_t t) { return s.t_us < t; });
  Vec3 sum = Vec3::Zero();
  std::size_t n = 0;
  for (auto it = lo; it != gyro.end() && it->t_us <= t_end_us; ++it, ++n) sum += undo ? undo->to_raw(it->value) : it->value;
  if (n < kMinHoldSamples) return std::nullopt;
  return Vec3(sum / static_cast<double>(n));
}

}  // namespace

Expected<SensorResult> gyro_bias_from_holds(std::span<const Sample> gyro, std::span<const std::pair<std::int64_t, std::int64_t>> holds_us,
                                            const FirmwareCalibration* undo) {
  std::vector<Vec3> means;
  for (const auto& [b, e] : holds_us)
    if (auto m = hold_mean(gyro, b, e, undo)) means.push_back(*m);
  if (means.size() < 2)
    return make_error(ErrorCode::kInsufficientData,
                      fmt::format("the gyro bias needs at least 2 still holds with gyro samples, got {}", means.size()));
  const double n = static_cast<double>(means.size());
  Vec3 bias = Vec3::Zero();
  for (const Vec3& m : means) bias += m / n;
  Vec3 var = Vec3::Zero();
  double before = 0, after = 0;
  for (const Vec3& m : means) {
    var += (m - bias).cwiseAbs2() / (n - 1);
    before += m.squaredNorm() / n;
    after += (m - bias).squaredNorm() / n;
  }
  SensorResult r;
  Calibration& c = r.calibration;
  c.sensor = SensorId{SensorKind::kGyro, 0};
  c.model = "gyro_bias";
  c.solver = "mean of the holds";
  c.param_names = {"bx", "by", "bz"};
  c.params = {-bias.x(), -bias.y(), -bias.z()};
  const Vec3 sd = (var / n).cwiseSqrt();
  c.sigma = {sd.x(), sd.y(), sd.z()};
  c.covariance = Eigen::MatrixXd(Eigen::Vector3d(var / n).asDiagonal());
  c.affine = Affine{Mat3::Identity(), -bias};
  c.raw_unit = c.calibrated_unit = "rad/s";
  r.target = Target{0, "rad/s", "zero rate in still holds", 0};
  r.before = Residuals{std::sqrt(before), 0, means.size()};
  r.after = Residuals{std::sqrt(after), 0, means.size()};
  r.summary.termination = Termination::kConverged;
  r.summary.params = c.params;
  r.summary.sigma = c.sigma;
  r.samples_used = means.size();
  return r;
}

}  // namespace imucal

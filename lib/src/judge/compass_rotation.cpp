// The rotation search of one compass (ArduPilot's COMPASS_AUTO_ROT idea on logged data): each
// listed rotation applied to the logged readings, a scale and an offset refitted (closed form),
// and the RMS vector error against the reference. A rotation that the symmetric soft iron of a
// fit could partly absorb (the 180° ones) is still told apart here, since only offset and scale
// are free.

#include <cmath>
#include <limits>

#include "imucal/compass_check.hpp"

namespace imucal::detail {

namespace {

// Rotations ArduPilot's search skips too: 26 and 27 equal 14 and 10, 38 is for one vehicle's
// leg compass, 41 (PITCH_7) is too close to NONE to tell.
bool searched(int id) { return id != 26 && id != 27 && id != 38 && id != 41; }

// RMS of e − (s·R·r + c), with s ≥ 0 and c the least-squares scale and offset.
double rms_after_fit(std::span<const Vec3> raw, std::span<const Vec3> e, const Mat3& R) {
  const double n = static_cast<double>(raw.size());
  Vec3 mr = Vec3::Zero(), me = Vec3::Zero();
  for (std::size_t k = 0; k < raw.size(); ++k) mr += R * raw[k] / n, me += e[k] / n;
  double sxy = 0, sxx = 0;
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const Vec3 x = R * raw[k] - mr, y = e[k] - me;
    sxy += x.dot(y), sxx += x.squaredNorm();
  }
  const double s = sxx > 0 ? std::max(0.0, sxy / sxx) : 0.0;
  double ss = 0;
  for (std::size_t k = 0; k < raw.size(); ++k) ss += (e[k] - me - s * (R * raw[k] - mr)).squaredNorm();
  return std::sqrt(ss / n);
}

}  // namespace

RotationCheck search_rotation(std::span<const Vec3> raw, std::span<const Vec3> expected, const CompassThresholds& th) {
  RotationCheck rc;
  rc.samples = raw.size();
  if (raw.size() < 10 || raw.size() != expected.size()) return rc;
  double best = std::numeric_limits<double>::infinity(), second = best;
  int best_id = 0;
  for (const SensorRotation& r : ardupilot_rotations()) {
    if (!searched(r.id)) continue;
    const double rms = rms_after_fit(raw, expected, r.matrix());
    if (r.id == 0) rc.rms_current_gauss = rms;
    if (rms < best) {
      second = best, best = rms, best_id = r.id;
    } else if (rms < second) {
      second = rms;
    }
  }
  rc.best_relative_id = best_id;
  rc.rms_best_gauss = best;
  rc.rms_second_gauss = second;
  rc.ratio = best > 0 ? rc.rms_current_gauss / best : 1.0;
  rc.wrong = best_id != 0 && rc.ratio > th.rotation_ratio;
  rc.ambiguous = best > 0 && second / best < 1.5;
  return rc;
}

}  // namespace imucal::detail

#pragma once
/// @file rejected_readings.hpp
/// Readings no sensor can produce (a damaged 1e308 between two holds), removed from a stream
/// before hold detection, the noise floor or a fit sees them.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// What reject_impossible_readings() removed from one stream.
struct RejectedReadings {
  SensorId sensor;              ///< the stream
  std::size_t count = 0;        ///< readings removed
  std::size_t of = 0;           ///< readings looked at
  double limit = 0;             ///< a component beyond ±limit (or not finite) is impossible, in `unit`
  std::string unit;             ///< "m/s^2", "rad/s", "gauss" or "counts"
  std::size_t first_index = 0;  ///< position in the stream of the first one removed
  bool timed = true;            ///< the stream has times (first_t_us means something)
  std::int64_t first_t_us = 0;  ///< time of the first one removed
  Vec3 first_value = Vec3::Zero();  ///< and its value (may be huge or non-finite)
  /// "1 impossible reading of 10743 rejected (a component beyond ±10000 m/s^2 or not finite,
  /// more than any accelerometer measures; first at t = 4.300 s: 1e+308, 0.2822, -9.916)".
  IMUCAL_EXPORT std::string message() const;
};

/// Largest |component| a sensor of `kind` can report in `unit`, far beyond any real range:
/// accelerometers 1e4 m/s² (≈ 1000 g; the widest MEMS parts measure ±400 g), gyros 1e3 rad/s
/// (MEMS parts measure up to ±4000 °/s ≈ 70 rad/s), magnetometers 100 gauss (the widest measure
/// ±49 G), raw counts 2³¹ (no sensor register is wider than 32 bits; also any other unit).
IMUCAL_EXPORT double impossible_limit(SensorKind kind, std::string_view unit);

/// The unit a stream is really in: `unit`, or "counts" when an SI unit is claimed but the
/// median magnitude is beyond any SI reading (accel 50 m/s², gyro 100 rad/s, mag 20 gauss: raw
/// counts, or milligauss read as gauss), so that such data are not all taken for impossible.
IMUCAL_EXPORT std::string effective_unit(std::span<const Sample> samples, SensorKind kind, std::string_view unit);
IMUCAL_EXPORT std::string effective_unit(std::span<const Vec3> values, SensorKind kind, std::string_view unit);

/// True when a reading is not finite or has a component beyond ±limit.
inline bool is_impossible(const Vec3& v, double limit) { return !(v.allFinite() && v.cwiseAbs().maxCoeff() <= limit); }

/// Removes (in place, order kept) every sample with a component beyond impossible_limit() of
/// its effective_unit() or not finite, and says how many and which was first.
IMUCAL_EXPORT RejectedReadings reject_impossible_readings(std::vector<Sample>* samples, SensorKind kind,
                                                          std::string_view unit);
/// The same for bare vectors of sensor `id` (no time base).
IMUCAL_EXPORT RejectedReadings reject_impossible_readings(std::vector<Vec3>* values, SensorId id,
                                                          std::string_view unit);

}  // namespace imucal

#pragma once
/// @file quality.hpp
/// Judging a calibration: coverage metrics, the checks each firmware would apply, what the
/// parameter uncertainty means in degrees, and which pose to add next.

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/device_slot.hpp"
#include "imucal/calibration.hpp"
#include "imucal/export.hpp"
#include "imucal/field_model.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/types.hpp"

namespace imucal {

struct SensorResult;
class Registry;

/// Magnetometer coverage on the unit sphere of calibrated directions (sensor frame).
struct SphereCoverage {
  /// MotionCal's 100 equal-area cells: 2 polar caps (|lat| > 78.52°), 2×15 temperate
  /// (42.84°–78.52°), 2×34 tropical (|lat| ≤ 42.84°). Points per cell.
  std::array<int, 100> cells{};
  double gaps_pct = 100;      ///< Σ cell weights: empty 1, one point 0.2, two 0.01 (MotionCal)
  double variance_pct = 0;    ///< 100·σ(|c|)/mean|c|
  double wobble_pct = 0;      ///< 100·|mean(cell centroid − ideal centre·mean|c|)|/mean|c| (intended centres)
  double fit_error_pct = 0;   ///< 100·RMS(|c| − target)/target (set by assess())
  /// ArduPilot's 80-section geodesic mask (icosahedron, each face split in 4): sections hit.
  std::array<bool, 80> geodesic{};
  int geodesic_hit = 0;
  int occupied = 0;           ///< MotionCal cells with at least one point
};

/// Cell index (0..99) of a direction in MotionCal's layout (fixed centres, see docs).
IMUCAL_EXPORT int motioncal_cell(const Vec3& direction);
/// Section index (0..79) of a direction on the 80-section geodesic grid.
IMUCAL_EXPORT int geodesic_section(const Vec3& direction);
/// Coverage of calibrated magnetometer vectors (the per-direction work on `threads` threads;
/// the result does not depend on their number).
IMUCAL_EXPORT SphereCoverage sphere_coverage(std::span<const Vec3> calibrated, unsigned threads = 1);

/// One check, with the value, the threshold and who applies it.
struct Check {
  std::string name;       ///< "residual_rms", "radius", "offset_x", ...
  std::string who;        ///< "px4", "ardupilot", "imucal": the text of `firmware` (JSON, reports)
  double value = 0;
  std::string unit;
  std::string threshold;  ///< "<= 16", "0.2 .. 0.7", ...
  bool pass = true;
  std::string message;    ///< "ArduPilot would fail: RMS 21.3 > 16 mGauss"
  std::optional<Firmware> firmware = std::nullopt;  ///< whose check; std::nullopt: imucal's own
};

/// Everything the verdict and the advice are made of.
struct Quality {
  std::vector<Check> checks;
  std::optional<SphereCoverage> sphere;          ///< magnetometer
  std::vector<std::string> faces_covered;        ///< accelerometer: of ±x, ±y, ±z
  double tilt_error_deg = 0;     ///< worst-case 1σ tilt error the accel σ imply (accel)
  double heading_error_deg = 0;  ///< worst-case 1σ heading error the mag σ imply, at the inclination
  double inclination_deg = 0;    ///< used for the heading error (see inclination_source)
  /// Where inclination_deg came from: "wmm", "measured" (the dip between calibrated gravity and
  /// field, no position) or "none" (neither: 0 assumed, the heading error is then a lower bound).
  std::string inclination_source = "none";
  std::vector<std::string> advice;  ///< what to do next, in words
  std::string verdict;           ///< one line: "PX4 would accept; ArduPilot would fail: ..."
};

/// Context for judging.
struct QualityContext {
  std::optional<ExpectedField> field;  ///< WMM at the position, if known
  /// Without a position: the inclination the run measured (dip angle − 90°), degrees.
  std::optional<double> measured_inclination_deg;
  const Registry* registry = nullptr;  ///< for the advisor's model (misalign observability)
  /// The sensor's firmware slot from the log: the check messages name its parameters
  /// (CAL_MAG1_XOFF, COMPASS_OFS2_X); without it, the sensor's instance.
  std::optional<DeviceSlot> device;
  unsigned threads = 1;  ///< for the per-sample coverage work (results do not depend on it)
};

/// Computes coverage, checks, uncertainty in degrees and advice for one calibrated sensor.
/// `raw` are the raw vectors the fit used (accel feature means or mag samples).
IMUCAL_EXPORT Quality assess(const SensorResult& result, std::span<const Vec3> raw, const QualityContext& ctx);

/// A pose in words, from the unit specific-force direction it reads (FRD body frame):
/// "level", "nose down", "tilted 45 deg between nose down and right side down", ...
IMUCAL_EXPORT std::string describe_direction(const Vec3& specific_force_dir);

/// How to hold the board so that the sensor-frame direction `sensor_dir` (FRD body) points
/// along the field (magnetic north, dipping by `inclination_deg`): the smallest turn from
/// level with the nose to magnetic north, in words: "point the nose north-east and 30 deg
/// down, right side 40 deg down (heading 45, pitch -30, roll +40 deg)". Angles are whole
/// degrees (yaw, pitch, roll in ZYX order).
IMUCAL_EXPORT std::string describe_field_pose(const Vec3& sensor_dir, double inclination_deg);

}  // namespace imucal

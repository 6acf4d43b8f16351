#pragma once
/// @file compass_check.hpp
/// Several compasses after their calibrations: ArduPilot's consistency check between them (the
/// angle of their field vectors in 3-D and in the XY plane, and the length of the XY difference),
/// which to trust and in which priority, and a compass mounted with the wrong rotation.
///
/// All vectors are in the body frame the firmware logs them in (ArduPilot's MAG: after
/// COMPASS_ORIENTn / AHRS_ORIENTATION), gauss.

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/flight_samples.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// One of ArduPilot's sensor rotations (COMPASS_ORIENTn, AHRS_ORIENTATION; PX4's CAL_MAGn_ROT
/// uses the same numbers up to 40). v_body = Rz(yaw)·Ry(pitch)·Rx(roll)·v_sensor.
struct SensorRotation {
  int id = 0;
  const char* name = "";  ///< "ROTATION_YAW_90"
  double roll_deg = 0, pitch_deg = 0, yaw_deg = 0;
  IMUCAL_EXPORT Mat3 matrix() const;
};

/// ArduPilot's rotation list 0..43 (ROTATION_NONE .. ROTATION_ROLL_315), in id order.
IMUCAL_EXPORT std::span<const SensorRotation> ardupilot_rotations();
/// The rotation with this id; nullptr when there is none.
IMUCAL_EXPORT const SensorRotation* ardupilot_rotation(int id);
/// The listed rotation equal to m (within 1e-3), nullptr when none is.
IMUCAL_EXPORT const SensorRotation* ardupilot_rotation_of(const Mat3& m);

/// ArduPilot's thresholds (AP_Compass.h: AP_COMPASS_MAX_XYZ_ANG_DIFF, _XY_ANG_DIFF, _XY_LENGTH_DIFF).
struct CompassThresholds {
  double max_xyz_angle_deg = 90;
  double max_xy_angle_deg = 60;
  double max_xy_length_diff_gauss = 0.2;  ///< 200 mGauss
  /// A pair (or a compass against the reference) is consistent when at most this fraction of the
  /// time-matched samples fails one of the three limits (ArduPilot checks one moment at a time).
  double max_fail_fraction = 0.05;
  /// A rotation is suggested when the vector RMS with the current mounting is this many times
  /// the best rotation's (ArduPilot's COMPASS_AUTO_ROT asks 4 of its second-best/best).
  double rotation_ratio = 2.0;
};

/// One compass as the check sees it.
struct CompassInput {
  SensorId id;
  std::vector<Sample> calibrated;  ///< the new calibration applied, body frame, gauss, time order
  std::vector<Sample> raw;         ///< decalibrated readings, body frame (same times), for the rotation search
  double lag_s = 0;                ///< magnetometer time minus attitude time (flight fit), else 0
  int orient_id = 0;               ///< the log's COMPASS_ORIENTn (0 when not given)
  bool orient_known = false;       ///< the log names it
  std::uint32_t device_id = 0;     ///< 0: unknown
  int slot = -1;                   ///< firmware calibration slot, −1 unknown
  double fit_rms_gauss = 0;        ///< the fit's own residual RMS (the quality when there is no reference)
  /// The calibration failed: `calibrated` holds the readings as logged (the log's own
  /// calibration); the compass is still compared and searched for a rotation, never trusted.
  std::string failed;
};

/// Statistics of one quantity over the time-matched samples.
struct SpreadStats {
  double median = 0, p95 = 0, max = 0;
};

/// Two compasses (or a compass and the WMM vector) compared sample by sample.
struct CompassComparison {
  SensorId a, b;                   ///< b: kMag instance −1 for the WMM reference
  std::size_t samples = 0;
  SpreadStats xyz_angle_deg, xy_angle_deg, xy_length_diff_gauss;
  double vector_rms_gauss = 0;     ///< RMS of |a − b|
  double fail_fraction = 0;        ///< samples that fail one of ArduPilot's three limits
  bool consistent = false;
};

/// The rotation search of one compass: which additional rotation of its readings agrees best
/// with the reference, and the COMPASS_ORIENTn that gives it.
struct RotationCheck {
  SensorId id;
  std::string reference;              ///< "wmm" (the WMM vector in the body frame by the log's attitude) or "mag0"
  std::size_t samples = 0;
  double rms_current_gauss = 0;       ///< as mounted now (offsets refitted)
  int best_relative_id = 0;           ///< the extra rotation applied to the logged readings
  double rms_best_gauss = 0;
  double rms_second_gauss = 0;        ///< the next-best rotation's
  double ratio = 1;                   ///< rms_current / rms_best
  bool wrong = false;                 ///< the current mounting is much worse than another rotation
  bool ambiguous = false;             ///< a second rotation is nearly as good (second / best < 1.5)
  int current_orient_id = 0;          ///< COMPASS_ORIENTn in the log (0 when not given)
  std::optional<int> suggested_orient_id;  ///< the listed rotation equal to best·current
  std::string suggestion;             ///< "COMPASS_ORIENT2 = 2 (ROTATION_YAW_90); PX4 CAL_MAG1_ROT = 2"
};

/// Which compass to trust, and its suggested priority.
struct CompassRank {
  SensorId id;
  std::uint32_t device_id = 0;
  int slot = -1;
  bool trusted = false;
  /// False: no verdict (not calibrated here, or nothing calibrated to compare it with): neither
  /// trusted nor to be disabled, and no parameter is suggested for it.
  bool judged = true;
  int priority = 0;                   ///< 1 = first; 0: not to be used (or not judged)
  double quality_gauss = 0;           ///< RMS vector error against the WMM vector (reference "wmm"), else the fit's residual
  std::string why;
};

struct CompassReport {
  std::string reference;                     ///< "wmm" or "mag0" or "none"
  CompassThresholds thresholds;
  std::vector<CompassComparison> pairs;      ///< every pair of compasses
  std::vector<CompassComparison> vs_reference;  ///< each compass against the WMM vector (reference "wmm")
  std::vector<RotationCheck> rotations;
  std::vector<CompassRank> ranking;          ///< in input order
  std::vector<std::string> suggestions;      ///< parameter lines: COMPASS_PRIO1_ID, COMPASS_PRIMARY, CAL_MAGn_PRIO, COMPASS_ORIENTn
  std::vector<std::string> notes;
};

/// The reference for a flight: the WMM vector (NED) turned into the body frame by the attitude.
struct CompassReference {
  std::span<const AttitudeSample> attitude;
  Vec3 field_ned_gauss = Vec3::Zero();
};

/// The check. `reference` empty: compasses are compared with each other and the rotation search
/// takes the first compass as the reference (ArduPilot's: the internal one). `firmware`
/// ("ardupilot", "px4", empty: both) picks the parameter names of the suggestions.
IMUCAL_EXPORT CompassReport check_compasses(std::span<const CompassInput> compasses, const std::optional<CompassReference>& reference,
                                            const std::string& firmware, const CompassThresholds& thresholds = {});

namespace detail {
/// The rotation search of one compass against reference vectors (e[k] beside raw[k]).
IMUCAL_EXPORT RotationCheck search_rotation(std::span<const Vec3> raw, std::span<const Vec3> expected, const CompassThresholds& th);
}  // namespace detail

}  // namespace imucal

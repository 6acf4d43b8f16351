#pragma once
/// @file flight_mag.hpp
/// Magnetometer calibration from an ordinary flight (the vector method): the expected field of
/// each sample is the WMM vector (NED) turned into the body frame by the log's attitude, so no
/// tumble is needed. Model, in the raw (decalibrated) readings' own axes:
///
///   calibrated = M · (raw + b) + k · u,   M = I + S, S symmetric
///   body_from_raw · calibrated = the field in the body frame
///
/// body_from_raw is the rotation the firmware turns the compass by (PX4 CAL_MAGn_ROT, ArduPilot
/// COMPASS_ORIENTn, the board's); b, S, k and their names stay in the compass's axes, which are
/// the axes of PX4's CAL_MAGn_* (ArduPilot's COMPASS_* are in the body frame: the exporter turns
/// them).
///
/// with b offsets (gauss), S soft iron (6 terms) and k the interference per unit of u: the
/// battery current in amperes (gauss/A) or, when no current is logged, the throttle 0..1
/// (gauss at full throttle); ArduPilot's COMPASS_MOT convention: added after the soft iron.

#include <cstdint>
#include <span>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/flight_samples.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// The attitude of ArduPilot's ATT (Euler angles, ZYX: yaw, then pitch, then roll), degrees.
IMUCAL_EXPORT Eigen::Quaterniond attitude_from_euler_deg(double roll_deg, double pitch_deg, double yaw_deg);

struct FlightMagOptions {
  double max_rate_rad_s = 1.0;      ///< samples taken while the attitude turns faster are dropped
  double max_lag_s = 0.3;           ///< the lag search spans ±max_lag_s
  double lag_step_s = 0.02;         ///< grid step of the search (refined by a parabola)
  double huber_gauss = 0.02;        ///< Huber loss scale on each residual component
  std::size_t max_samples = 20000;  ///< evenly thinned to at most this many (speed)
  /// A parameter is determined when every direction of the information matrix it takes part in
  /// has a 1σ below its tolerance: offsets 2 mG, soft iron 0.005, interference 0.2 mG/A.
  double tol_offset_gauss = 0.002, tol_soft = 0.005, tol_current_gauss_per_a = 0.0002;
  double tol_throttle_gauss = 0.005;  ///< interference per unit throttle (5 mG at full throttle)
  bool fit_lag = true;              ///< false: lag 0
  unsigned threads = 1;             ///< the lag search's solves in parallel
};

/// What the flight gives: the magnetometer's raw readings (gauss, decalibrated), the log's
/// attitude, the battery current and the throttle (either may be empty; the current is taken
/// when both are logged, neither: no interference term) and the expected field.
struct FlightMagInput {
  std::span<const Sample> mag;
  std::span<const AttitudeSample> attitude;
  std::span<const CurrentSample> current;
  Vec3 field_ned_gauss = Vec3::Zero();  ///< the WMM vector at the flight's place and date
  std::span<const ThrottleSample> throttle = {};
  /// The rotation from the readings' axes into the body frame (identity: they are in the body frame).
  Mat3 body_from_raw = Mat3::Identity();
  /// The log's own calibration, where the flight's undetermined terms are held, as the firmware
  /// applies it: body = M·(raw + b) + k·u, M = body_from_raw·S with S symmetric (a log whose M
  /// is not that is held at identity).
  std::optional<Affine> log_calibration;
  Vec3 log_per_unit = Vec3::Zero();  ///< the log's k (body frame), gauss per unit of log_per_unit_source
  std::string log_per_unit_source;   ///< "current", "throttle" or "" (none applied)
};

struct FlightMagResult {
  Affine affine;                          ///< M and b (the readings' axes)
  Vec3 per_unit_gauss = Vec3::Zero();     ///< k, gauss per ampere or per unit throttle (the readings' axes)
  bool has_current = false;               ///< the interference term was part of the model
  std::string interference_source;        ///< "current", "throttle", or "" (none)
  double lag_s = 0;                       ///< magnetometer time minus attitude time
  /// All parameter names in model order: b_x b_y b_z s_xx s_yy s_zz s_xy s_xz s_yz [k_x k_y k_z].
  std::vector<std::string> param_names;
  std::vector<double> params;             ///< their values (held ones at the log's calibration)
  std::vector<double> sigma;              ///< 1σ (0 for the held ones)
  std::vector<std::string> determined;    ///< fitted from the flight
  std::vector<std::string> undetermined;  ///< held at the log's own calibration (or none: identity/zero)
  bool held_at_log = false;               ///< the held terms are the log's calibration (else identity/zero)
  double rms_before_gauss = 0;            ///< |raw − expected| (vector), RMS over samples used
  double rms_after_gauss = 0;             ///< |calibrated − expected|
  std::size_t samples_used = 0;
  int iterations = 0;                     ///< Ceres iterations of the final fit
  std::vector<double> cost_history;       ///< the final fit's cost per iteration (mean robust cost per sample)
  bool converged = false;                 ///< Ceres ended on a tolerance (not the iteration limit)
  std::size_t dropped_fast = 0;           ///< dropped for fast rotation
  std::size_t dropped_no_attitude = 0;    ///< outside the attitude's time span
  std::vector<std::string> warnings;
};

/// The interference input of a flight: the current when it varies, else the throttle; each
/// sample's u. `source` gets "current", "throttle" or "" (neither).
IMUCAL_EXPORT std::vector<CurrentSample> interference_input(std::span<const CurrentSample> current, std::span<const ThrottleSample> throttle,
                                                            std::string* source);

/// The flight calibration. Errors (kInsufficientData) say what is missing.
IMUCAL_EXPORT Expected<FlightMagResult> calibrate_mag_flight(const FlightMagInput& input, const FlightMagOptions& options = {});

/// Several flights of one magnetometer pooled into one fit (--combine): each flight keeps its
/// own attitude, field vector, current or throttle and lag (`lags_s[i]`, e.g. its own fit's);
/// offsets, soft iron and interference are shared, so a term one flight leaves undetermined is
/// determined when another observes it. The interference follows the current when every flight
/// logs it, else the throttle when every flight logs that, else none (a warning says so).
/// lag_s of the result is the first flight's.
IMUCAL_EXPORT Expected<FlightMagResult> calibrate_mag_flights(std::span<const FlightMagInput> inputs, std::span<const double> lags_s,
                                                              const FlightMagOptions& options = {});

}  // namespace imucal

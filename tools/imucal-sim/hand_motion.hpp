#pragma once
// A board moved by a person: minimum-jerk turns between poses, holds by hand (tremor and sway)
// or on a table, a drifting gyro bias, datasheet noise, timestamp jitter, dropped samples and
// optional motor vibration. The attitude is integrated exactly, and the gyro is its derivative.

#include <cstdint>
#include <string>
#include <vector>

#include "simulate.hpp"

namespace imucal::sim {

struct HandOptions {
  double rate_hz = 200;
  double move_min_s = 0.8, move_max_s = 2.5;   ///< each minimum-jerk move, drawn per move
  double hold_min_s = 1.5, hold_max_s = 5.0;   ///< each hold, drawn per pose
  bool on_table = false;                       ///< rest on a table: no tremor, no sway
  double tremor_deg = 0.03;                    ///< physiological tremor amplitude (8–12 Hz)
  double sway_deg = 0.1;                       ///< slow sway amplitude (0.2–0.5 Hz)
  double pose_error_deg = 4;                   ///< a person places each pose by eye: σ of the tilt error
  bool random_yaw = true;                      ///< each pose at a random heading (false: all at north)
  double translation_m = 0.04;                 ///< hand translation during a move, up to
  double gyro_bias_max_rps = 0.05;             ///< initial bias, uniform per axis
  double gyro_bias_walk_rps_rts = 1e-4;        ///< bias random walk, rad/s/√s
  /// The gyro's scale and misalignment: calibrated = gyro_M · (raw − bias), so
  /// raw = gyro_M⁻¹ · ω + bias (identity: a perfect gyro).
  Mat3 gyro_M = Mat3::Identity();
  std::string imu = "icm42688p", mag = "ist8310";
  double jitter_frac = 0.05;                   ///< timestamp jitter, fraction of the period (uniform ±)
  double drop_prob = 0.002;                    ///< probability a sample is lost
  bool vibration = false;                      ///< motor-like vibration (80–200 Hz and harmonic)
  double tumble_s = 60;                        ///< tumble after the poses
  double gravity_mps2 = 9.80665;
  Vec3 field_world_gauss = Vec3(0.2, 0.0, 0.45);  ///< NED
  std::uint64_t seed = 1;
};

/// One hold as the person made it: the time the board was at rest (no commanded motion).
struct HoldSpan {
  double t_begin_s = 0, t_end_s = 0;
  Vec3 down_body = Vec3::Zero();  ///< unit specific-force direction in the body
};

struct HandRecording {
  std::vector<Sample> samples;  ///< accel, gyro and mag (instance 0), time-ordered per sensor
  std::vector<HoldSpan> holds;
  std::vector<float> move_rate_dps;  ///< commanded turn rate at each accel sample (no tremor), °/s
  double tumble_begin_s = 0;
  Vec3 gyro_bias_start_rps = Vec3::Zero();
  Vec3 gyro_bias_mean_rps = Vec3::Zero();   ///< the drifting bias averaged over the holds
  Vec3 accel_sigma = Vec3::Zero(), gyro_sigma = Vec3::Zero(), mag_sigma = Vec3::Zero();  ///< per-sample noise
};

/// Holds at `directions` (each with a random yaw), moves between them, then a tumble.
/// Fails (empty samples) for an unknown imu or mag name.
HandRecording simulate_hand_recording(const Truth& truth, const std::vector<Vec3>& directions, const HandOptions& options);

/// The position of a minimum-jerk move at τ ∈ [0, 1] (0 → 1), and its first and second
/// derivatives with respect to τ.
struct MinJerk {
  double s, ds, dds;
};
MinJerk min_jerk(double tau);

}  // namespace imucal::sim

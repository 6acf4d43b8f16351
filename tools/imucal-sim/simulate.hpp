#pragma once
// A small IMU simulator with known truth: the raw readings a sensor with a given
// calibration error would produce while the board is held in poses and tumbled.

#include <cstdint>
#include <random>
#include <vector>

#include "imucal/imucal.hpp"

namespace imucal::sim {

/// The truth: calibrated = M·(raw + b) for each sensor (so raw = M⁻¹·true − b).
struct Truth {
  Affine accel;
  Affine mag;
  Vec3 gyro_bias_rps = Vec3::Zero();
};

struct RecordingOptions {
  double rate_hz = 100;
  double hold_s = 4;            ///< each still pose
  double move_s = 2;            ///< each transition between poses
  double tumble_s = 60;         ///< tumble after the poses (0: none)
  double accel_noise = 0.02;    ///< per-axis σ of raw accel (raw units)
  double gyro_noise = 0.002;    ///< rad/s
  double mag_noise = 0.002;     ///< per-axis σ of raw mag (raw units)
  double gravity_mps2 = 9.80665;
  Vec3 field_world_gauss = Vec3(0.2, 0.0, 0.45);  ///< NED
  std::uint32_t seed = 1;
};

/// Unit specific-force directions (body FRD) of the course's ten poses.
std::vector<Vec3> course_directions();
/// n directions spread over the sphere (Fibonacci lattice).
std::vector<Vec3> sphere_directions(int n);

/// A recording: holds at `directions` with random yaw, smooth moves between them, then a
/// tumble. Samples of accel (instance 0), gyro and mag, time-ordered per sensor.
std::vector<Sample> simulate_recording(const Truth& truth, const std::vector<Vec3>& directions,
                                       const RecordingOptions& options);

/// Feature points directly: the raw mean of `count` samples with white noise σ per axis, and
/// the exact covariance σ²/count of that mean.
std::vector<FeaturePoint> simulate_feature_points(const Affine& truth, const std::vector<Vec3>& directions,
                                                  double magnitude, double sigma, std::size_t count,
                                                  std::mt19937_64& rng);

/// Magnetometer samples of a tumble: uniformly random directions, raw with white noise.
std::vector<Vec3> simulate_mag_sphere(const Affine& truth, std::size_t n, double field, double sigma,
                                      std::mt19937_64& rng);

/// A plausible truth for tests: small scale and cross-axis errors and offsets.
Truth example_truth();

}  // namespace imucal::sim

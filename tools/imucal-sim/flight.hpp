#pragma once
// A simulated flight for the compass's flight calibration: level legs and 360° turns, the
// attitude as the autopilot logs it (with a little error), battery current that follows the
// throttle, and a magnetometer with known hard iron, soft iron, interference (per ampere of
// current, or per unit of throttle) and lag.

#include <cstdint>
#include <string>
#include <vector>

#include "imucal/flight_samples.hpp"
#include "imucal/types.hpp"

namespace imucal::sim {

struct FlightSpec {
  double duration_s = 300;
  double mag_hz = 50, att_hz = 25, current_hz = 10;
  double bank_deg = 2;          ///< roll in the turns (level flight: a few degrees)
  double pitch_deg = 1;         ///< pitch swing amplitude
  double turn_rate_deg_s = 20;  ///< yaw rate in the turns
  double mag_noise_gauss = 0.003, att_noise_deg = 0.05;  ///< white noise (an EKF's attitude is smooth)
  bool soft_iron_zz = false;    ///< truth has s_zz (which level flight cannot determine: the z axis sees a constant field)
  Vec3 field_ned_gauss = Vec3(0.2345, 0.0521, -0.5203);  ///< Canberra, about 2015
  /// What the interference follows: "current" (logged as BAT) or "throttle" (CTUN ThO; no
  /// current logged).
  std::string interference = "current";
  /// The messages the attitude is logged as (ATT, AHR2, XKQ, XKF1, NKQ, NKF1): the first carries
  /// the attitude the magnetometer saw, the others an estimate off by wrong_yaw_deg in yaw (so a
  /// fit on the wrong one shows).
  std::vector<std::string> attitude_messages{"ATT"};
  double wrong_yaw_deg = 8;
  std::uint32_t seed = 1;
  int compasses = 1;            ///< how many magnetometers (each with its own errors)
  int second_rotation_id = 0;   ///< the second compass is mounted turned by this ArduPilot rotation (COMPASS_ORIENT2 stays 0)
  /// Several flights of one vehicle (--combine): the compasses' errors (with s_zz, whatever the
  /// flight) from this seed, the motion's noise from `seed`; 0: the errors from `seed` too.
  std::uint32_t vehicle_seed = 0;
  double load_swing = 1;        ///< how much throttle and current vary (0: a steady load, 1: climbs and turns)
  std::uint32_t mag_device_id = 0;  ///< the first compass's device id in the log (0: the writer's default)
  /// Where the throttle is logged (no current): "" the default (CTUN ThO, PX4 actuator_motors),
  /// "RCOU" (the motors' PWM, no CTUN) or "actuator_outputs" (PX4: PWM, no actuator_motors).
  std::string throttle_log;
  /// PX4 ULog only: the first compass mounted turned, as PX4 describes it: CAL_MAG0_ROT (-1: an
  /// internal compass, turned by the board's SENS_BOARD_ROT) and the board's level trim
  /// SENS_BOARD_{X,Y,Z}_OFF (degrees); its readings (and errors) are in its own axes.
  int px4_mag_rot = -1;
  int px4_board_rot = 0;
  Vec3 px4_board_off_deg = Vec3::Zero();
  /// The CAL_MAG0_ROT the log says (-2: px4_mag_rot, the mounting): a compass set up wrong.
  int px4_mag_rot_logged = -2;
  std::uint32_t px4_version = 0x010E00FFu;  ///< ver_sw_release (0xMMmmpptt): 1.14.0
  std::uint32_t px4_slot_id = 0;            ///< CAL_MAG0_ID (0: the compass's device id)
};

/// The rotation a FlightSpec's PX4 parameters give (body = R·compass), built here from the
/// rotation list and the board trim as roll, pitch, yaw about x, y, z (PX4's Euler order).
Mat3 px4_body_from_compass(const FlightSpec& s);

/// The errors the magnetometer was given: raw = (I+S)⁻¹(B_body − k·u) − b, stamped lag late; u
/// the current (A) or the throttle (0..1).
struct FlightTruth {
  Vec3 b_gauss = Vec3::Zero();
  Mat3 S = Mat3::Zero();
  Vec3 k_gauss_per_unit = Vec3::Zero();  ///< gauss per ampere, or per unit throttle
  double lag_s = 0;
  /// In the order of FlightMagResult::param_names: b_x b_y b_z s_xx s_yy s_zz s_xy s_xz s_yz k_x k_y k_z.
  std::vector<double> params() const;
};

/// A further compass: its own errors, and the rotation it is mounted with (what COMPASS_ORIENTn
/// should say): logged = Rot(rotation_id)ᵀ · (the reading in the body frame).
struct ExtraCompass {
  FlightTruth truth;
  int rotation_id = 0;
  std::vector<Sample> mag;               ///< raw as logged, gauss (the first compass's times)
};

struct FlightRecording {
  FlightTruth truth;
  std::vector<ExtraCompass> more;        ///< compasses 2, 3, ...
  std::vector<Sample> mag;               ///< raw, gauss
  std::vector<AttitudeSample> attitude;  ///< as logged
  std::vector<CurrentSample> current;    ///< empty when the interference follows the throttle
  std::vector<ThrottleSample> throttle;  ///< always (the current follows it)
  std::vector<double> roll_deg, pitch_deg, yaw_deg;  ///< the logged attitude as Euler angles (ATT)
  std::vector<std::string> attitude_messages;        ///< FlightSpec's, for the log writers
  double wrong_yaw_deg = 0;
  Vec3 field_ned_gauss = Vec3::Zero();   ///< the field the magnetometers saw (NED)
  std::uint32_t mag_device_id = 0;       ///< FlightSpec's
  std::string throttle_log;              ///< FlightSpec's
  int px4_mag_rot = -1;                  ///< FlightSpec's
  int px4_board_rot = 0;                 ///< FlightSpec's
  int px4_mag_rot_logged = -2;           ///< FlightSpec's
  std::uint32_t px4_version = 0x010E00FFu;  ///< FlightSpec's
  std::uint32_t px4_slot_id = 0;            ///< FlightSpec's
  Vec3 px4_board_off_deg = Vec3::Zero(); ///< FlightSpec's
};

FlightRecording simulate_flight(const FlightSpec& spec);

}  // namespace imucal::sim

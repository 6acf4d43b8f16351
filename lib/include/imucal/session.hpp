#pragma once
/// @file session.hpp
/// A live calibration session: talks MAVLink to a vehicle (or replays a log), undoes the
/// autopilot's calibration, guides the accelerometer poses and the magnetometer tumble, fits
/// after every new point and produces the same result as imucal-batch.
///
/// The session is driven by its caller and never starts a thread: hand it the bytes that
/// arrive (`feed`), call `poll` with the time every few tens of milliseconds and send the
/// bytes it returns, read `snapshot()` to draw. A ground station's event loop can host it.
/// Times are microseconds of the caller's clock (Unix time for recordings).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/calibrate.hpp"
#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/field_model.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/registry.hpp"
#include "imucal/sample_sink.hpp"
#include "imucal/types.hpp"

namespace imucal {

enum class SessionPhase {
  kConnecting,  ///< waiting for the vehicle's HEARTBEAT
  kParameters,  ///< reading the vehicle's parameters (its current calibration)
  kAccel,       ///< accelerometer: hold still in each of the course's 10 poses
  kMag,         ///< magnetometer: tumble through every direction
  kFinished,    ///< collection over; finish() gives the result
};
IMUCAL_EXPORT std::string_view to_string(SessionPhase p);

struct SessionOptions {
  std::uint8_t sysid = 255;    ///< imucal's MAVLink system id (a ground station's)
  std::uint8_t compid = 190;   ///< MAV_COMP_ID_MISSIONPLANNER
  int target_sysid = -1;       ///< vehicle to talk to; −1: the first autopilot heard
  /// Send heartbeats, stream requests and parameter requests. Off when replaying a log.
  bool talk = true;
  /// The instruction while no heartbeat has come: how to connect over this link ("start SITL
  /// sending to UDP port 14550"); empty: "connect the board by USB".
  std::string connect_hint;
  double imu_rate_hz = 100;    ///< requested IMU message rate
  double gps_rate_hz = 2;
  /// A still period becomes a feature point after this long (its still core, from the moment
  /// stillness began), so a pose held for 2 s gives a point.
  double hold_s = 1.5;
  /// The accelerometer phase ends when every parameter of the model is determined and the
  /// worst-case 1σ tilt error the covariance predicts is at most this, degrees.
  double tilt_goal_deg = 0.05;
  /// ... or, once every parameter is determined, when no hold has come for this long (the
  /// person has gone on to the tumble): the goal is then reported as not met.
  double accel_patience_s = 20;
  /// The magnetometer phase also needs the predicted worst-case 1σ heading error at most this.
  double heading_goal_deg = 0.5;
  /// The course's ten poses are a requirement, not guidance (`--poses course`).
  bool require_course_poses = false;
  double duplicate_deg = 12;   ///< a new point closer than this to an existing one is refused
  double link_timeout_s = 3;   ///< no frame for this long: the link is reported lost
  /// The parameter download gives up after this long (a vehicle announcing 65000 parameters
  /// would take hours of retries) and goes on with what arrived, saying why.
  double params_timeout_s = 120;
  AccelTaskOptions accel;      ///< model, solver, gravity (local gravity once a position is known)
  MagTaskOptions mag;          ///< model, solver (the WMM field once a position is known)
  std::optional<GeoPosition> position;  ///< else from the vehicle's GPS
  FieldModel field_model = FieldModel::kWmm;  ///< the WMM of the date, or WMMHR (the crustal field too)
  /// Coverage that ends the magnetometer phase: MotionCal gaps at most this, and this many of
  /// ArduPilot's 80 geodesic sections hit.
  double mag_gaps_goal_pct = 15;
  int mag_sections_goal = 70;
  std::size_t mag_min_samples = 300;
  /// Undo these parameters instead of the vehicle's own (replay of a log without parameters).
  std::optional<ParamSet> decal_params;
};

/// One of the course's poses on the checklist.
struct PoseCheck {
  std::string name, words;
  bool done = false;
};

/// The live fit of one sensor.
struct LiveFit {
  bool valid = false;
  std::string model;
  std::string error;                 ///< why there is no fit yet ("need 6 points, have 4")
  Residuals before, after;           ///< |raw| − target and |calibrated| − target, in `unit`
  std::string unit;                  ///< of the residuals: "m/s^2", "gauss" or "normalized" (no position)
  std::vector<std::string> names;    ///< parameter names (display_params(): in the units of M and b)
  std::vector<double> values, sigma; ///< and their values ± 1σ
  std::vector<std::string> units;    ///< unit of each ("" dimensionless)
  double tilt_error_deg = 0;         ///< accel: worst-case 1σ tilt error
  double heading_error_deg = 0;      ///< mag: worst-case 1σ heading error
  std::string verdict;
  std::string target;                ///< "9.80619 m/s^2 (normal_gravity)"
};

/// Progress of a parameter write (or restore).
struct WriteProgress {
  enum class State { kIdle, kWriting, kVerifying, kDone, kFailed } state = State::kIdle;
  std::size_t total = 0, written = 0, verified = 0;
  std::vector<std::string> confirmed;   ///< names the vehicle echoed (took), in order
  std::vector<std::string> mismatches;  ///< "CAL_ACC0_XOFF: wrote 0.1, vehicle has 0"
  std::string message;
};

/// Everything a screen draws, as a value (copy it; it does not change under you).
struct SessionSnapshot {
  SessionPhase phase = SessionPhase::kConnecting;
  std::string status;        ///< one line: link state, what happened last
  std::string instruction;   ///< one line for the user: "hold still: nose down"
  bool link_up = false;
  std::string firmware;      ///< "px4", "ardupilot", "" (unknown): to_string of firmware_kind()
  std::string firmware_version;
  int mavlink_version = 0;
  int vehicle_sysid = -1;
  std::vector<std::pair<std::string, double>> rates_hz;  ///< message name → measured rate
  std::uint64_t frames = 0, bad_crc = 0, lost_frames = 0;
  std::optional<GeoFix> gps;
  std::optional<ExpectedField> field;                ///< WMM and gravity at the position
  std::size_t params_received = 0, params_total = 0;
  std::string accel_source, mag_source;              ///< "SCALED_IMU (decalibrated)"
  std::string accel_refusal, mag_refusal;            ///< why the data cannot be decalibrated
  bool have_accel = false, have_mag = false;
  Vec3 accel_raw = Vec3::Zero(), accel_cal = Vec3::Zero();  ///< m/s²; cal = with the live fit
  Vec3 mag_raw = Vec3::Zero(), mag_cal = Vec3::Zero();      ///< gauss; cal in `mag_cal_unit`
  std::string mag_cal_unit = "gauss";  ///< "normalized" when the live fit has no position (no WMM)
  std::vector<PoseCheck> poses;                      ///< the course's 10 poses
  std::size_t accel_points = 0;
  bool still = false;
  double hold_progress = 0;                          ///< of the current hold, 0..1
  std::string current_pose;                          ///< the pose being held, in words
  LiveFit accel_fit, mag_fit;
  std::array<int, 100> mag_cells{};                  ///< MotionCal cells (see quality.hpp)
  double mag_gaps_pct = 100;
  int mag_sections = 0;                              ///< of 80 geodesic sections
  std::size_t mag_samples = 0;
  bool accel_complete = false, mag_complete = false; ///< the phase's goals are met
  std::string accel_progress, mag_progress;          ///< what the phase still needs, in words
  std::optional<Vec3> gyro_bias_rps;                 ///< the gyro's bias from the holds so far (raw, rad/s)
  Vec3 gyro_bias_sigma_rps = Vec3::Zero();           ///< its 1 sigma per axis
  std::size_t gyro_bias_holds = 0;                   ///< holds it comes from
  std::string advice;                                ///< the pose advisor's next suggestion
  WriteProgress write;
  std::vector<std::string> events;                   ///< the last few things that happened
  std::uint64_t events_total = 0;                    ///< events so far (the newest is events.back())
  double elapsed_s = 0;
  std::optional<Firmware> firmware_kind() const { return firmware_from_string(firmware); }
};

/// A parameter as the vehicle reported it.
struct VehicleParam {
  double value = 0;
  int type = 9;  ///< MAV_PARAM_TYPE
};

/// The snapshot as JSON (keys as the struct's fields; phase and write state as names), for
/// hosts in other languages.
IMUCAL_EXPORT std::string snapshot_to_json(const SessionSnapshot& snapshot, int indent = -1);

class IMUCAL_EXPORT Session {
 public:
  Session(const Registry& registry, SessionOptions options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// Bytes received from the vehicle at `now_us`.
  void feed(std::span<const std::uint8_t> bytes, std::int64_t now_us);
  /// Advances timers (heartbeat, retries, live fits) and returns the bytes to send now.
  std::vector<std::uint8_t> poll(std::int64_t now_us);
  /// The host's link closed (unplugged, reboot) or came back: collection pauses meanwhile.
  void link_lost(const std::string& why, std::int64_t now_us);
  void link_restored(const std::string& what, std::int64_t now_us);

  /// Decoded samples from a log that is not MAVLink (replay of ULog, DataFlash, CSV, ...):
  /// streams (on_stream says whether calibrated), samples in time order, parameters, info
  /// ("firmware"), fixes. Only instance 0 of each sensor is used.
  SampleSink& samples();

  // Commands (what the keys do).
  void set_phase(SessionPhase phase);
  /// Ends the current phase and moves to the next (accel → mag → finished).
  void accept_phase();
  /// Drops the newest accelerometer point.
  void discard_last_point();

  /// Fits every sensor with all the data collected (what imucal-batch would produce for the
  /// recording), judged and ready for to_json() and the exporters.
  InputResult finish();
  /// The parameters of `result` in the detected firmware's convention (exporter "px4" or
  /// "ardupilot"), as name → value.
  Expected<ParamSet> parameters_for(const InputResult& result) const;
  /// The current vehicle values of `names` as a QGroundControl .params text (the backup).
  /// Refused when one is missing or not finite (a backup must be restorable).
  Expected<std::string> backup_text(const std::vector<std::string>& names) const;
  /// Starts writing `params` to the vehicle (PARAM_SET each with its type, wait for the echo,
  /// then read every value back). Progress in snapshot().write. Save a backup first.
  /// Refused when a parameter is unknown or its current value is not finite (named).
  Expected<void> write_parameters(const ParamSet& params);
  /// Stops a running write (state kFailed with `why`); what was echoed stays in write.confirmed.
  void cancel_write(const std::string& why);

  /// Parameters the vehicle reported (name → value and type).
  const std::map<std::string, VehicleParam>& vehicle_params() const;
  SessionSnapshot snapshot() const;
  /// Every MAVLink frame received and sent, as a tlog (8-byte big-endian µs + frame): the
  /// recording that imucal-batch and `imucal-tui LOG` replay.
  const std::vector<std::uint8_t>& recording() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imucal

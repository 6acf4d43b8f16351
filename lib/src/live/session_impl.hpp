#pragma once
// The session's state, shared by its three parts: the MAVLink side (session_link.cpp), the
// collection and live fits (session_collect.cpp) and the commands/snapshot (session.cpp).

#include <deque>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "imucal/mavlink.hpp"
#include "imucal/mavlink_messages.hpp"
#include "imucal/plugin/device_clock.hpp"
#include "imucal/session.hpp"
#include "imucal/static_detector.hpp"

namespace imucal {

struct Session::Impl {
  Impl(const Registry& r, SessionOptions o);

  const Registry& registry;
  SessionOptions opt;
  SessionPhase phase = SessionPhase::kConnecting;
  std::int64_t now_us = 0, start_us = -1;

  // ---- link (session_link.cpp) ----
  mavlink::Parser parser;
  mavlink::Sender sender;
  std::vector<std::uint8_t> out;        // bytes to send at the next poll
  std::vector<std::uint8_t> recording;  // tlog of every frame in and out
  int vehicle_sys = -1, vehicle_comp = -1;
  std::optional<Firmware> firmware;  // from the heartbeat or the replayed log's info
  std::string firmware_version;
  mavlink::ParamEncoding encoding = mavlink::ParamEncoding::kBytewise;
  int mavlink_version = 0;
  bool link_up = false, host_link_down = false;
  std::string status;
  std::int64_t last_frame_us = -1, last_heartbeat_sent_us = -1'000'000'000'000;
  int last_seq = -1;
  std::uint64_t lost_frames = 0;
  // Stream requests: re-sent until the stream is seen, and after every reconnect/reboot.
  std::int64_t streams_requested_us = -1;
  int stream_requests = 0;
  // Measured rates.
  std::map<std::string, std::uint64_t> rate_count;
  std::map<std::string, double> rates_hz;
  std::int64_t rate_window_us = -1;
  void handle_frame(const mavlink::Frame& f);
  void record(const std::vector<std::uint8_t>& frame_bytes);
  void send(std::uint32_t msgid, const std::vector<std::uint8_t>& payload);
  void request_streams();
  void link_timers();

  // ---- parameters (session_params.cpp) ----
  struct Param {
    mavlink::ParamWire wire;
    int index = -1;
  };
  std::map<std::string, Param> params;
  std::map<std::string, VehicleParam> params_view;
  std::vector<bool> have_index;
  std::size_t params_total = 0, params_received = 0;
  bool params_done = false;
  std::int64_t params_last_us = -1, params_request_us = -1, params_started_us = -1;
  int list_requests = 0;
  std::map<int, int> index_tries;
  void handle_param_value(const mavlink::Frame& f);
  void param_timers();
  void params_complete(const std::string& why);
  // Writing.
  struct PendingWrite {
    std::string name;
    double value = 0;
    mavlink::ParamWire wire;
    int tries = 0;
    std::int64_t sent_us = -1;
    bool echoed = false, verified = false;
    double readback = 0;
  };
  std::vector<PendingWrite> writes;
  WriteProgress write;
  void write_timers();

  // ---- collection (session_collect.cpp) ----
  struct Stream {
    std::vector<Sample> logged;    // as streamed, monotonic session time
    std::optional<FirmwareCalibration> decal;
    bool calibrated = false;       // the firmware calibrated it (needs decal)
    std::string source;
    plugin::DeviceClock clock;     // the device's time, monotonic over reboots
    bool any = false;
    Vec3 latest_logged = Vec3::Zero();
  };
  Stream accel, gyro, mag;
  std::vector<Sample> pending;     // samples that arrived before the parameters
  std::string accel_refusal, mag_refusal;
  bool decal_ready = false;
  // Replay: stream choice and calibrated flags from on_stream.
  std::map<std::pair<int, int>, bool> replay_calibrated;
  bool sample_replay = false;  // fed through samples(), not MAVLink
  ParamSet replay_params;
  void on_sample(SensorKind kind, std::int64_t device_us, const Vec3& v, const std::string& source, bool calibrated);
  void store(const Sample& s);
  void build_decal();
  Vec3 to_raw(const Stream& s, const Vec3& v) const { return s.decal ? s.decal->to_raw(v) : v; }

  // Accelerometer points.
  struct Point {
    FeaturePoint fp;     // of logged samples
    Vec3 raw = Vec3::Zero();
    std::string pose;    // course pose name or "other"
  };
  std::vector<Point> points;
  struct UsedHold {
    std::int64_t t_begin_us, t_end_us;
    std::size_t point;  // index into points (may be stale after a discard)
    std::size_t count;  // samples the point holds
  };
  std::vector<UsedHold> used_holds;  // holds taken as points, session µs
  /// The spans of the holds kept as points (the gyro bias comes from them).
  std::vector<std::pair<std::int64_t, std::int64_t>> kept_hold_spans() const {
    std::vector<std::pair<std::int64_t, std::int64_t>> v;
    for (const UsedHold& u : used_holds)
      if (u.point != SIZE_MAX) v.emplace_back(u.t_begin_us, u.t_end_us);
    return v;
  }
  HoldTracker holds{StaticOptions{}};
  bool holds_ready = false;
  std::size_t holds_seen = 0, rejected_seen = 0;
  void consider_hold(const StaticInterval& iv, bool closed);
  std::string accel_missing() const;
  bool moving_past_patience() const;  // determined, and no hold for accel_patience_s  // empty when the accelerometer phase's goals are met
  std::string mag_missing() const;
  bool still = false;
  double hold_progress = 0;
  std::string holding_words;
  std::int64_t last_detect_us = -1;
  void detect(bool force);
  void fit_accel();
  std::optional<SensorResult> accel_result;
  LiveFit accel_fit;

  // Magnetometer.
  std::int64_t last_mag_fit_us = -1;
  std::size_t mag_fit_samples = 0;
  std::optional<SensorResult> mag_result;
  LiveFit mag_fit;
  SphereCoverage coverage;
  void fit_mag();
  // Quality (checks, coverage, σ in degrees) of a fit, copied into the live view if given.
  void judge(SensorResult& r, std::span<const Vec3> raw, LiveFit* fit) const;
  QualityContext quality_context() const;
  void update_coverage();
  std::string mag_advice;

  // Field and gravity.
  std::optional<GeoFix> gps;
  std::optional<GeoPosition> position;
  std::optional<ExpectedField> field;
  void on_fix(const GeoFix& f);
  AccelTaskOptions accel_options() const;
  MagTaskOptions mag_options() const;

  // Phases and events.
  std::deque<std::string> events;
  std::uint64_t events_total = 0;
  void event(const std::string& e);
  void advance_phase();
  bool accel_complete() const;
  bool mag_complete() const;

  class SampleInput;
  std::unique_ptr<SampleSink> sample_input;
};

}  // namespace imucal

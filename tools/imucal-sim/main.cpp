// imucal-sim: writes a synthetic recording with known calibration errors as imucal CSV.
#include <algorithm>
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <random>

#include "hand_motion.hpp"
#include "simulate.hpp"
#include "tlog_out.hpp"
#include "flight_log.hpp"
#include "imucal/field_model.hpp"
#include "imucal/gps_time.hpp"
#include "warmup_logs.hpp"

using namespace imucal;

namespace {

// A PX4 ULog of the recording (sensor_accel/gyro/mag in the formats PX4 writes), repeated
// with its time shifted until the file has about `mb` MB: poses and tumble in every pass.
int write_ulog(const std::string& path, double mb, const std::vector<Sample>& rec) {
  std::string s("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8);
  auto put64 = [&](std::uint64_t v) { s.append(reinterpret_cast<const char*>(&v), 8); };
  auto msg = [&](char type, const std::string& p) {
    const std::uint16_t n = static_cast<std::uint16_t>(p.size());
    s.append(reinterpret_cast<const char*>(&n), 2);
    s.push_back(type);
    s += p;
  };
  put64(0);
  msg('B', std::string(40, '\0'));
  const char* topics[3] = {"sensor_accel", "sensor_gyro", "sensor_mag"};
  for (const char* t : topics) {
    msg('F', std::string(t) + ":uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
                              "float temperature;uint32_t error_count;uint8_t[7] _padding0");
  }
  for (int i = 0; i < 3; ++i) {
    std::string a(1, '\0');
    const std::uint16_t id = static_cast<std::uint16_t>(i);
    a.append(reinterpret_cast<const char*>(&id), 2);
    a += topics[i];
    msg('A', a);
  }
  const std::size_t n = rec.size() / 3;  // accel, gyro, mag: n samples each, same times
  if (n == 0) return 1;
  const std::size_t target = static_cast<std::size_t>(mb * 1e6);
  s.reserve(target + 1024);
  const std::size_t header_bytes = s.size();
  const std::int64_t pass_us = rec[n - 1].t_us - rec[0].t_us + 1000000;
  std::size_t passes = 0, rows = 0;
  for (std::int64_t shift = 1000000 - rec[0].t_us; s.size() < target; shift += pass_us, ++passes) {
    for (std::size_t k = 0; k < n && s.size() < target; ++k, ++rows) {
      for (std::uint16_t i = 0; i < 3; ++i) {
        const Sample& x = rec[i * n + k];
        const std::uint64_t t = static_cast<std::uint64_t>(x.t_us + shift);
        std::string d(2 + 8 + 8 + 4 + 4 * 5, '\0');
        std::memcpy(&d[0], &i, 2);
        std::memcpy(&d[2], &t, 8);
        std::memcpy(&d[10], &t, 8);
        const std::uint32_t dev = 1000u + i;
        std::memcpy(&d[18], &dev, 4);
        const float v[5] = {static_cast<float>(x.value.x()), static_cast<float>(x.value.y()), static_cast<float>(x.value.z()),
                            40.0f, 0.0f};
        std::memcpy(&d[22], v, sizeof v);
        msg('D', d);
      }
    }
  }
  if (auto w = write_file_atomic(path, s); !w) {
    std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
    return 1;
  }
  // Whole passes and the part of the last one: "1 pass" of a 109 s recording once meant 15 s of it.
  const std::size_t whole = rows / n, part = rows % n;
  const double part_s = part == 0 ? 0 : static_cast<double>(rec[part - 1].t_us - rec[0].t_us) * 1e-6;
  const double pass_s = static_cast<double>(pass_us) * 1e-6;
  const std::string passes_text =
      whole == 0 ? fmt::format("only the first {:.0f} s of the {:.0f} s recording", part_s, pass_s)
                 : fmt::format("{} whole pass{} of the recording ({:.0f} s each){}", whole, whole == 1 ? "" : "es", pass_s,
                               part == 0 ? "" : fmt::format(" and the first {:.0f} s of another", part_s));
  std::fprintf(stderr, "imucal-sim: wrote %.1f MB of ULog to %s: %zu rows, %s\n", static_cast<double>(s.size()) / 1e6, path.c_str(),
               rows, passes_text.c_str());
  if (whole == 0) {
    const double row_bytes = rows == 0 ? 3 * 45.0 : static_cast<double>(s.size() - header_bytes) / static_cast<double>(rows);
    const double need_mb = std::ceil((static_cast<double>(header_bytes) + row_bytes * static_cast<double>(n)) / 1e5) / 10;
    std::fprintf(stderr, "imucal-sim: warning: --ulog-mb %g is too small for one whole pass (poses, then the tumble); "
                 "--ulog-mb %.1f or more holds a whole pass\n", mb, need_mb);
  }
  return 0;
}



// Every option as given.
struct SimArgs {
  std::string out, truth_out;
  int poses = 10;
  double rows = 0, tumble_s = 60, rate = 100, accel_noise = 0.02, mag_noise = 0.002;
  unsigned seed = 1;
  double ulog_mb = 0;
  bool tlog = false;
  std::optional<double> lat, lon;
  double alt_m = 0;
  std::string motion = "hand", imu = "icm42688p", mag = "ist8310", support = "hand";
  std::vector<double> hold_range{1.5, 5.0}, move_range{0.8, 2.5};
  bool vibration = false;
  double gyro_bias_max = 0.05, drop_prob = 0.002;
  double warmup_s = 0, weather_pa_per_h = 0;
  std::vector<double> temp_range{10, 55};
  bool tcal_active = false;
  double flight_s = 0, flight_bank_deg = 2;
  std::string flight_interference = "current";
  std::vector<std::string> flight_attitude{"ATT"};
  int flight_compasses = 1, flight_rotate = 0;
  std::uint32_t flight_vehicle = 0, flight_device_id = 0;
  std::string flight_load = "varying", flight_throttle_log = "default";
};

void declare_options(CLI::App& app, SimArgs& a) {
  app.add_option("-o,--out", a.out, "file to write: CSV, or the log --tlog, --ulog-mb, --warmup or --flight makes")->required();
  app.add_option("--poses", a.poses, "still poses: 10 = the course's, other n = spread over the sphere");
  app.add_option("--tumble", a.tumble_s, "tumble duration after the poses, s");
  app.add_option("--rows", a.rows, "make the recording this many rows long (extends the tumble)");
  app.add_option("--rate", a.rate, "sample rate, Hz");
  app.add_option("--accel-noise", a.accel_noise, "accelerometer noise, m/s^2 per axis");
  app.add_option("--mag-noise", a.mag_noise, "magnetometer noise, gauss per axis");
  app.add_option("--seed", a.seed, "random seed");
  app.add_option("--truth", a.truth_out, "write the true calibration as JSON here");
  app.add_flag("--tlog", a.tlog, "instead of CSV, write a PX4-style MAVLink tlog (SCALED_IMU, parameters, GPS) as imucal-tui records");
  app.add_option("--lat", a.lat, "--tlog: also stream GPS_RAW_INT at this latitude, degrees (the WMM then sets the field)");
  app.add_option("--lon", a.lon, "--tlog: GPS longitude, degrees");
  app.add_option("--ulog-mb", a.ulog_mb,
                 "instead of CSV, write a PX4 ULog of about this many MB: the recording (poses, then the tumble) as "
                 "sensor_accel/gyro/mag at 1 kHz (or --rate), repeated to reach the size");
  app.add_option("--motion", a.motion, "hand: a person's minimum-jerk moves and holds of 1.5-5 s; legacy: constant-rate turns, 4 s holds")
      ->check(CLI::IsMember({"hand", "legacy"}))->capture_default_str();
  app.add_option("--imu", a.imu, "hand: accel/gyro noise from this datasheet")
      ->check(CLI::IsMember({"icm42688p", "bmi088", "icm20602"}))->capture_default_str();
  app.add_option("--mag", a.mag, "hand: magnetometer noise from this datasheet")
      ->check(CLI::IsMember({"ist8310", "rm3100", "lis3mdl"}))->capture_default_str();
  app.add_option("--support", a.support, "hand: held by hand (tremor, sway) or resting on a table")
      ->check(CLI::IsMember({"hand", "table"}))->capture_default_str();
  app.add_option("--hold-range", a.hold_range, "hand: each hold lasts between LO and HI s")->expected(2)->capture_default_str();
  app.add_option("--move-range", a.move_range, "hand: each move lasts between LO and HI s")->expected(2)->capture_default_str();
  app.add_option("--gyro-bias", a.gyro_bias_max, "hand: gyro bias up to this, rad/s per axis (drifts slowly)")->capture_default_str();
  app.add_option("--drop", a.drop_prob, "hand: probability that a sample is lost")->capture_default_str();
  app.add_flag("--vibration", a.vibration, "hand: add motor-like vibration (80-200 Hz)");
  app.add_option("--warmup", a.warmup_s,
                 "instead: a still warm-up of this many s (thermal calibration), written as a PX4 ULog (-o *.ulg) or an "
                 "ArduPilot DataFlash log (-o *.bin): accel, gyro and baro offsets follow known cubics in temperature (--truth)");
  app.add_option("--temp-range", a.temp_range, "warm-up: the chip's temperature from LO towards HI, degC")->expected(2)->capture_default_str();
  app.add_option("--weather", a.weather_pa_per_h, "warm-up: the room's pressure drifts by this many Pa per hour");
  app.add_option("--flight", a.flight_s,
                 "instead: a flight of this many s (level legs, 360 deg turns) as an ArduPilot DataFlash log (-o *.bin: the attitude "
                 "messages, BAT, CTUN, MAG, GPS) or a PX4 ULog (-o *.ulg: vehicle_attitude, battery_status or actuator_motors, "
                 "sensor_mag, vehicle_gps_position): known hard/soft iron, interference, lag; GPS at --lat/--lon (default "
                 "Canberra, 2015-11-21); --truth");
  app.add_option("--flight-bank", a.flight_bank_deg, "flight: roll in the turns, degrees (level flight: a few)")->capture_default_str();
  app.add_option("--flight-interference", a.flight_interference,
                 "flight: the interference follows the battery current (BAT logged) or the throttle (CTUN ThO only, no current)")
      ->check(CLI::IsMember({"current", "throttle"}))->capture_default_str();
  app.add_option("--flight-attitude", a.flight_attitude,
                 "flight: the messages the attitude is logged as (ATT, AHR2, XKF1, NKF1, XKQ, NKQ); the first carries the true "
                 "attitude, the others one 8 deg off in yaw")
      ->delimiter(',')->check(CLI::IsMember({"ATT", "AHR2", "XKF1", "NKF1", "XKQ", "NKQ"}))->capture_default_str();
  app.add_option("--flight-compasses", a.flight_compasses, "flight: this many compasses (MAG instances 0..n-1, each with its own errors)")
      ->check(CLI::Range(1, 4))->capture_default_str();
  app.add_option("--flight-rotate", a.flight_rotate,
                 "flight: mount the second compass turned by this ArduPilot rotation (COMPASS_ORIENT value, 0-43) while the log "
                 "keeps COMPASS_ORIENT2 = 0; --truth names it")
      ->check(CLI::Range(0, 43))->capture_default_str();
  app.add_option("--flight-vehicle", a.flight_vehicle,
                 "flight: the compasses' errors (hard/soft iron with s_zz, interference, lag) from this seed and the noise from "
                 "--seed: several flights of one vehicle, for imucal-batch --combine (0: the errors from --seed)")->capture_default_str();
  app.add_option("--flight-load", a.flight_load,
                 "flight: varying (throttle and current follow climbs and turns) or steady (a constant load: the interference "
                 "is not observable)")->check(CLI::IsMember({"varying", "steady"}))->capture_default_str();
  app.add_option("--flight-throttle-log", a.flight_throttle_log,
                 "flight, --flight-interference throttle: where the throttle is logged: default (CTUN ThO; PX4 actuator_motors), "
                 "RCOU (the motors' PWM, no CTUN; SERVO1-4_FUNCTION motors, MOT_PWM_MIN/MAX 1100/1900) or actuator_outputs (PX4: "
                 "PWM, no actuator_motors; PWM_MAIN_FUNC1-4 motors, PWM_MAIN_MIN/MAXn 1100/1900)")
      ->check(CLI::IsMember({"default", "RCOU", "actuator_outputs"}))->capture_default_str();
  app.add_option("--flight-device-id", a.flight_device_id,
                 "flight: the first compass's device id (COMPASS_DEV_ID, or CAL_MAG0_ID and sensor_mag's device_id; 0: the default)")
      ->capture_default_str();
  app.add_flag("--tcal-active", a.tcal_active, "warm-up, DataFlash: the firmware applied an (older) INS_TCAL1 correction to the logged IMU");
}

int write_or_say(const std::string& path, const std::string& text);

// --flight: a DataFlash log whose magnetometer sees the WMM vector of its place and date.
int write_flight(const SimArgs& a, const CLI::App& app) {
  if (!(a.out.ends_with(".bin") || a.out.ends_with(".BIN") || a.out.ends_with(".ulg") || a.out.ends_with(".ulog"))) {
    std::fprintf(stderr, "imucal-sim: --flight writes a DataFlash log (-o NAME.bin) or a ULog (-o NAME.ulg), not %s\n", a.out.c_str());
    return 2;
  }
  sim::FlightPlace place;
  if (a.lat) place.lat_deg = *a.lat;
  if (a.lon) place.lon_deg = *a.lon;
  GeoPosition where{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"};
  auto f = expected_field(where);
  if (!f) {
    std::fprintf(stderr, "imucal-sim: no WMM there: %s\n", f.error().message.c_str());
    return 1;
  }
  sim::FlightSpec s;
  s.duration_s = a.flight_s;
  s.seed = a.seed;
  s.bank_deg = a.flight_bank_deg;
  s.pitch_deg = std::max(1.0, a.flight_bank_deg / 3);
  s.soft_iron_zz = a.flight_bank_deg >= 20;
  s.interference = a.flight_interference;
  s.attitude_messages = a.flight_attitude;
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  if (a.flight_rotate != 0 && a.flight_compasses < 2) {
    std::fprintf(stderr, "imucal-sim: --flight-rotate turns the second compass: give --flight-compasses 2 or more\n");
    return 2;
  }
  s.compasses = a.flight_compasses;
  s.second_rotation_id = a.flight_rotate;
  const bool ulog = a.out.ends_with(".ulg") || a.out.ends_with(".ulog");
  // The ULog flight has one compass and vehicle_attitude only: refuse what it would ignore.
  for (const char* o : {"--flight-compasses", "--flight-rotate", "--flight-attitude"})
    if (ulog && app.count(o)) {
      std::fprintf(stderr, "imucal-sim: %s goes with a DataFlash flight (-o NAME.bin); the ULog flight has one compass and "
                           "vehicle_attitude only\n", o);
      return 2;
    }
  s.vehicle_seed = a.flight_vehicle;
  s.load_swing = a.flight_load == "steady" ? 0.0 : 1.0;
  s.mag_device_id = a.flight_device_id;
  s.throttle_log = a.flight_throttle_log == "default" ? "" : a.flight_throttle_log;
  if (!s.throttle_log.empty() && (a.flight_interference != "throttle" || (s.throttle_log == "RCOU") == ulog)) {
    std::fprintf(stderr, "imucal-sim: --flight-throttle-log %s goes with --flight-interference throttle and a %s output\n", s.throttle_log.c_str(),
                 s.throttle_log == "RCOU" ? "DataFlash (-o NAME.bin)" : "ULog (-o NAME.ulg)");
    return 2;
  }
  const sim::FlightRecording r = sim::simulate_flight(s);
  if (!a.truth_out.empty())
    if (int rc = write_or_say(a.truth_out, sim::flight_truth_json(r)); rc != 0) return rc;
  if (int rc = write_or_say(a.out, ulog ? sim::flight_ulog(r, place) : sim::flight_dataflash(r, place)); rc != 0) return rc;
  // What the file holds: DataFlash writes every compass's MAG, and the attitude up to the last MAG.
  const std::size_t mags = r.mag.size() * (ulog ? 1 : 1 + r.more.size());
  const std::int64_t last_us = r.mag.empty() ? -1 : r.mag.back().t_us;
  const auto atts = ulog ? r.attitude.size() : static_cast<std::size_t>(std::count_if(r.attitude.begin(), r.attitude.end(), [&](const AttitudeSample& x) {
    return x.t_us <= last_us;
  }));
  std::string as;
  for (const std::string& m : ulog ? std::vector<std::string>{"vehicle_attitude"} : a.flight_attitude) as += (as.empty() ? "" : ", ") + m;
  std::fprintf(stderr, "imucal-sim: wrote a %.0f s flight (%zu %s from %d compass%s, %zu %s%s) to %s\n", a.flight_s, mags,
               ulog ? "sensor_mag" : "MAG", ulog ? 1 : a.flight_compasses, (ulog ? 1 : a.flight_compasses) == 1 ? "" : "es", atts,
               ulog || a.flight_attitude.size() == 1 ? "" : "each of ", as.c_str(), a.out.c_str());
  return 0;
}

// --warmup: the recording, in the log format the output's name asks for.
int write_warmup(const SimArgs& a) {
  sim::WarmupOptions o;
  o.duration_s = a.warmup_s;
  o.rate_hz = a.rate;
  o.temp_start_degc = a.temp_range[0];
  o.temp_end_degc = a.temp_range[1];
  o.imu = a.imu;
  o.weather_pa_per_h = a.weather_pa_per_h;
  o.seed = a.seed;
  const sim::WarmupRecording w = sim::simulate_warmup(o, sim::example_truth().accel);
  const bool dataflash = a.out.size() > 4 && (a.out.ends_with(".bin") || a.out.ends_with(".BIN"));
  if (!dataflash && !(a.out.ends_with(".ulg") || a.out.ends_with(".ulog"))) {
    std::fprintf(stderr, "imucal-sim: --warmup writes a ULog (-o NAME.ulg) or a DataFlash log (-o NAME.bin), not %s\n", a.out.c_str());
    return 2;
  }
  if (a.tcal_active && !dataflash) {
    std::fprintf(stderr, "imucal-sim: --tcal-active is ArduPilot's INS_TCAL1: it needs a DataFlash output (-o NAME.bin)\n");
    return 2;
  }
  sim::ArduPilotWarmupState fw;
  if (a.tcal_active) fw.tcal = sim::example_active_tcal(w);
  if (!a.truth_out.empty())
    if (int rc = write_or_say(a.truth_out, sim::warmup_truth_json(w)); rc != 0) return rc;
  if (int rc = write_or_say(a.out, dataflash ? sim::warmup_dataflash(w, fw) : sim::warmup_ulog(w)); rc != 0) return rc;
  std::fprintf(stderr, "imucal-sim: wrote a %.0f s warm-up (%.1f to %.1f degC, %zu IMU samples, %zu baro) to %s\n", a.warmup_s,
               w.temperature.front().temp_degc, w.temperature.back().temp_degc, w.accel.size(), w.baro.size(), a.out.c_str());
  return 0;
}

// The first option out of range, or "".
std::string out_of_range(const SimArgs& a) {
  if (!(a.rate > 0 && a.rate <= 100000)) return "--rate must be in (0, 100000] Hz";
  if (!(a.rows >= 0)) return "--rows must not be negative";
  if (!(a.ulog_mb >= 0 && a.ulog_mb <= 100000)) return "--ulog-mb must be in [0, 100000]";
  if (!(a.tumble_s >= 0 && a.tumble_s <= 1e6)) return "--tumble must be in [0, 1e6] s";
  if (a.poses < 0 || a.poses > 10000) return "--poses must be in [0, 10000]";
  if (!(a.accel_noise >= 0) || !(a.mag_noise >= 0)) return "noise must not be negative";
  if (!(a.hold_range[0] > 0 && a.hold_range[1] >= a.hold_range[0])) return "--hold-range needs 0 < LO <= HI";
  if (!(a.move_range[0] > 0 && a.move_range[1] >= a.move_range[0])) return "--move-range needs 0 < LO <= HI";
  if (!(a.gyro_bias_max >= 0) || !(a.drop_prob >= 0 && a.drop_prob < 1)) return "--gyro-bias >= 0 and --drop in [0, 1)";
  if (!(a.warmup_s >= 0 && a.warmup_s <= 86400)) return "--warmup must be in [0, 86400] s";
  if (!(a.temp_range[0] > -60 && a.temp_range[1] < 120 && a.temp_range[0] < a.temp_range[1]))
    return "--temp-range needs -60 < LO < HI < 120 degC";
  if (!std::isfinite(a.weather_pa_per_h) || std::abs(a.weather_pa_per_h) > 1000) return "--weather must be within +-1000 Pa/h";
  return {};
}

struct Simulated {
  std::vector<Sample> samples;
  std::string holds_json = "[]";  // the hand profile's exact hold spans
};

// The recording of the options' motion profile (rows > 0 stretches the tumble to that length).
Simulated simulate(const SimArgs& a, const sim::Truth& truth, sim::RecordingOptions o) {
  const auto dirs = a.poses == 10 ? sim::course_directions() : sim::sphere_directions(a.poses);
  Simulated out;
  if (a.motion == "legacy") {
    if (a.rows > 0) o.tumble_s = std::max(0.0, a.rows / a.rate - (a.poses * o.hold_s + (a.poses - 1) * o.move_s));
    out.samples = sim::simulate_recording(truth, dirs, o);
    return out;
  }
  sim::HandOptions h;
  h.rate_hz = a.rate, h.tumble_s = o.tumble_s, h.seed = a.seed, h.imu = a.imu, h.mag = a.mag;
  h.on_table = a.support == "table";
  h.hold_min_s = a.hold_range[0], h.hold_max_s = a.hold_range[1];
  h.move_min_s = a.move_range[0], h.move_max_s = a.move_range[1];
  h.gyro_bias_max_rps = a.gyro_bias_max, h.drop_prob = a.drop_prob, h.vibration = a.vibration;
  if (a.rows > 0) {
    const double pose_s = a.poses * (h.hold_min_s + h.hold_max_s) / 2 + (a.poses - 1) * (h.move_min_s + h.move_max_s) / 2;
    h.tumble_s = std::max(0.0, a.rows / a.rate - pose_s);
  }
  sim::HandRecording r = sim::simulate_hand_recording(truth, dirs, h);
  out.samples = std::move(r.samples);
  out.holds_json = "[";
  for (std::size_t i = 0; i < r.holds.size(); ++i)
    out.holds_json += fmt::format("{}{{\"t_begin_s\": {:.6f}, \"t_end_s\": {:.6f}}}", i ? ", " : "", r.holds[i].t_begin_s,
                                  r.holds[i].t_end_s);
  out.holds_json += "]";
  return out;
}

int write_or_say(const std::string& path, const std::string& text) {
  if (auto w = write_file_atomic(path, text); !w) {
    std::fprintf(stderr, "imucal-sim: %s\n", w.error().message.c_str());
    return 1;
  }
  return 0;
}

std::string truth_json(const sim::Truth& truth, const sim::RecordingOptions& o, const std::string& holds_json) {
  auto aff = [](const Affine& a) {
    return fmt::format("{{\"M\": [[{},{},{}],[{},{},{}],[{},{},{}]], \"b\": [{},{},{}]}}", a.M(0, 0), a.M(0, 1), a.M(0, 2), a.M(1, 0),
                       a.M(1, 1), a.M(1, 2), a.M(2, 0), a.M(2, 1), a.M(2, 2), a.b(0), a.b(1), a.b(2));
  };
  return fmt::format("{{\"accel\": {}, \"mag\": {}, \"field_gauss\": {}, \"holds\": {}}}\n", aff(truth.accel), aff(truth.mag),
                     o.field_world_gauss.norm(), holds_json);
}

std::string csv_text(const std::vector<Sample>& s) {
  const std::size_t n = s.size() / 3;
  std::string text = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  text.reserve(n * 100);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &a = s[i].value, &g = s[n + i].value, &m = s[2 * n + i].value;
    fmt::format_to(std::back_inserter(text), "{:.6f},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g}\n",
                   static_cast<double>(s[i].t_us) * 1e-6, a.x(), a.y(), a.z(), g.x(), g.y(), g.z(), m.x(), m.y(), m.z());
  }
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"imucal-sim: synthetic IMU recording (poses + tumble) with known truth, as CSV (or a tlog, ULog or DataFlash log:\n"
               "--tlog, --ulog-mb; --warmup and --flight make other recordings)"};
  SimArgs a;
  declare_options(app, a);
  CLI11_PARSE(app, argc, argv);
  if (std::string why = out_of_range(a); !why.empty()) {
    std::fprintf(stderr, "imucal-sim: %s\n", why.c_str());
    return 2;
  }
  if (a.ulog_mb > 0 && app.count("--rate") == 0) a.rate = 1000;  // what PX4 logs at full rate
  if (a.warmup_s > 0) return write_warmup(a);
  if (app.count("--flight") && !(a.flight_s > 0 && a.flight_s <= 86400)) {  // 0 would fall through to a CSV tumble
    std::fprintf(stderr, "imucal-sim: --flight %g is out of range: give (0, 86400] s\n", a.flight_s);
    return 2;
  }
  if (a.flight_s > 0) return write_flight(a, app);
  if (app.count("--tcal-active") || app.count("--temp-range") || app.count("--weather")) {
    std::fprintf(stderr, "imucal-sim: --temp-range, --weather and --tcal-active go with --warmup\n");
    return 2;
  }
  sim::RecordingOptions o;
  o.rate_hz = a.rate;
  o.tumble_s = a.tumble_s;
  o.accel_noise = a.accel_noise;
  o.mag_noise = a.mag_noise;
  o.seed = a.seed;
  const sim::Truth truth = sim::example_truth();
  const Simulated sim_rec = simulate(a, truth, o);
  const std::vector<Sample>& s = sim_rec.samples;
  if (!a.truth_out.empty())
    if (int rc = write_or_say(a.truth_out, truth_json(truth, o, sim_rec.holds_json)); rc != 0) return rc;
  const std::size_t n = s.size() / 3;
  if (a.ulog_mb > 0) return write_ulog(a.out, a.ulog_mb, s);
  if (a.tlog) {
    const auto gps = a.lat && a.lon ? std::optional<std::array<double, 3>>(std::array<double, 3>{*a.lat, *a.lon, a.alt_m}) : std::nullopt;
    if (int rc = write_or_say(a.out, sim::tlog_of(s, gps)); rc != 0) return rc;
    std::fprintf(stderr, "imucal-sim: wrote %zu SCALED_IMU frames to %s\n", n, a.out.c_str());
    return 0;
  }
  if (int rc = write_or_say(a.out, csv_text(s)); rc != 0) return rc;
  std::fprintf(stderr, "imucal-sim: wrote %zu rows to %s\n", n, a.out.c_str());
  return 0;
}

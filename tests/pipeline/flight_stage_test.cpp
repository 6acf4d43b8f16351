// Stage fit's flight method end to end: imucal-sim's flight written as a DataFlash log (ATT,
// BAT, MAG, GPS), read back, the WMM vector of its GPS place and date, and auto picking the
// flight fit because the samples cover only part of the sphere; the truth within 3σ.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fstream>

#include "flight_log.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/gps_time.hpp"
#include "imucal/pipeline.hpp"
#include "imucal/registry.hpp"
#include "imucal/compass_check.hpp"
#include "pipeline/flight_fit.hpp"

using namespace imucal;

namespace {

std::string write_flight(const std::string& name, const sim::FlightSpec& s0, sim::FlightRecording* rec) {
  const sim::FlightPlace place;
  auto f = expected_field(GeoPosition{place.lat_deg, place.lon_deg, place.alt_m, year_from_utc_us(place.utc_us), "sim"});
  EXPECT_TRUE(f);
  sim::FlightSpec s = s0;
  s.field_ned_gauss = Vec3(f->X_nT, f->Y_nT, f->Z_nT) * 1e-5;
  *rec = sim::simulate_flight(s);
  const std::string path = std::string(IMUCAL_TEST_TMP) + "/" + name;
  const bool ulog = name.ends_with(".ulg");
  std::ofstream(path, std::ios::binary) << (ulog ? sim::flight_ulog(*rec, place) : sim::flight_dataflash(*rec, place));
  return path;
}

// The magnetometers of a log through the pipeline (method "" : auto).
Expected<InputResult> run_mag(const std::string& path, const std::string& method = "") {
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  if (!method.empty()) o.mag_method = method;
  return calibrate_input(Registry::with_builtins(), path, o);
}

// The flight's magnetometer result read back through the pipeline (method forced).
SensorResult flight_result(const std::string& path) {
  auto r = run_mag(path, "flight");
  EXPECT_TRUE(r) << r.error().message;
  if (!r || r->calibrations.size() != 1) {
    ADD_FAILURE() << (r && !r->failures.empty() ? r->failures[0].error.message : "no calibration");
    return {};
  }
  return r->calibrations[0];
}

void expect_truth_within(double n_sigma, const SensorResult& m, const sim::FlightRecording& rec, const std::string& what) {
  const std::vector<double> truth = rec.truth.params();
  const Calibration& c = m.calibration;
  ASSERT_EQ(c.params.size(), truth.size()) << what;
  int free = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (c.sigma[i] == 0) continue;  // held
    ++free;
    EXPECT_LT(std::abs(c.params[i] - truth[i]), n_sigma * c.sigma[i]) << what << ": " << c.param_names[i] << " " << c.params[i] << " truth " << truth[i];
  }
  EXPECT_GE(free, 10) << what;
}

}  // namespace

// A log with several attitude estimates: the EKF's (core 0 of XKQ/NKF1: the simulator writes a
// core 1 30° off in yaw), then ATT, then AHR2; the others 8° off in yaw. The same flight through
// each source the reader takes gives the same fit (a wrong source or core would move it by far
// more than its σ) and the truth (one seed: 4σ; the pulls over many seeds are in tests/fit).
TEST(FlightStage, TakesTheBestAttitudeTheLogHolds) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"XKQ", "ATT", "AHR2"}, "XKQ"}, {{"NKF1", "AHR2"}, "NKF1"}, {{"ATT", "AHR2"}, "ATT"}, {{"AHR2"}, "AHR2"}};
  std::vector<double> first;
  for (const auto& [messages, want] : cases) {
    sim::FlightSpec s;
    s.seed = 11;
    s.attitude_messages = messages;
    sim::FlightRecording rec;
    const SensorResult m = flight_result(write_flight("flight_att_" + want + ".bin", s, &rec));
    ASSERT_TRUE(m.flight) << want;
    EXPECT_EQ(m.flight->attitude_source, want);
    expect_truth_within(4, m, rec, want);
    const Calibration& c = m.calibration;
    if (first.empty()) first = c.params;
    ASSERT_EQ(c.params.size(), first.size());
    for (std::size_t i = 0; i < first.size(); ++i)
      EXPECT_LE(std::abs(c.params[i] - first[i]), 0.2 * c.sigma[i] + 1e-9) << want << " " << c.param_names[i];
  }
}

// The preference is by source, not by fit: with ATT wrong and AHR2 right, ATT is still taken
// (and said), and the fit shows it.
TEST(FlightStage, AWrongPreferredAttitudeShowsInTheResiduals) {
  sim::FlightSpec s;
  s.seed = 12;
  sim::FlightRecording rec;
  s.attitude_messages = {"ATT", "AHR2"};
  const SensorResult good = flight_result(write_flight("flight_att_good.bin", s, &rec));
  s.attitude_messages = {"AHR2", "ATT"};
  const SensorResult bad = flight_result(write_flight("flight_att_bad.bin", s, &rec));
  ASSERT_TRUE(good.flight && bad.flight);
  EXPECT_EQ(bad.flight->attitude_source, "ATT");
  EXPECT_GT(bad.flight->rms_after_gauss, 2 * good.flight->rms_after_gauss);
}

// No current logged: CTUN's throttle carries the interference, per unit throttle.
TEST(FlightStage, ThrottleInterferenceWithoutCurrent) {
  for (std::uint32_t seed : {21u, 22u}) {
    sim::FlightSpec s;
    s.seed = seed;
    s.interference = "throttle";
    sim::FlightRecording rec;
    const SensorResult m = flight_result(write_flight("flight_throttle.bin", s, &rec));
    ASSERT_TRUE(m.flight);
    EXPECT_EQ(m.flight->interference_source, "throttle");
    expect_truth_within(3, m, rec, "throttle seed " + std::to_string(seed));
  }
}

// The same flights as PX4 logs them: vehicle_attitude, battery_status or actuator_motors.
TEST(FlightStage, Px4UlogFlightWithCurrentOrThrottle) {
  for (const std::string interference : {"current", "throttle"}) {
    sim::FlightSpec s;
    s.seed = 31;
    s.interference = interference;
    sim::FlightRecording rec;
    const SensorResult m = flight_result(write_flight("flight_" + interference + ".ulg", s, &rec));
    ASSERT_TRUE(m.flight) << interference;
    EXPECT_EQ(m.flight->attitude_source, "vehicle_attitude");
    EXPECT_EQ(m.flight->interference_source, interference);
    expect_truth_within(3, m, rec, "ulog " + interference);
  }
}

// A PX4 compass mounted turned: its readings (and errors) in its own axes, CAL_MAG0_ROT (or,
// internal, SENS_BOARD_ROT) and a board trim saying how. The fit takes the rotation from the
// parameters: the truth within 3σ in the compass's axes, the rotation in the result equal to the
// simulator's, the heading against the log's yaw good in the body frame, the compass check
// finding no wrong mounting, and CAL_MAG0_* through PX4's formula giving the calibrated field.
TEST(FlightStage, ARotatedPx4CompassIsFittedInItsOwnAxes) {
  struct Case {
    int rot, board_rot;
    Vec3 trim_deg;
  };
  for (const Case& k : {Case{0, 0, Vec3::Zero()}, Case{4, 0, Vec3::Zero()}, Case{-1, 16, Vec3::Zero()}, Case{2, 0, Vec3(1.5, -0.75, 2.0)}}) {
    sim::FlightSpec s;
    s.seed = 33;
    // Banked: level flight leaves the vertical axis's scale unseen, and which axis of the compass
    // is vertical depends on its mounting (the simulator's truth has no soft iron on z only).
    s.bank_deg = 35, s.pitch_deg = 12, s.soft_iron_zz = true;
    s.px4_mag_rot = k.rot, s.px4_board_rot = k.board_rot, s.px4_board_off_deg = k.trim_deg;
    const std::string what = fmt::format("CAL_MAG0_ROT {} SENS_BOARD_ROT {}", k.rot, k.board_rot);
    sim::FlightRecording rec;
    const std::string path = write_flight(fmt::format("flight_rot{}_{}.ulg", k.rot + 1, k.board_rot), s, &rec);
    auto r = run_mag(path);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r->calibrations.size(), 1u) << what << ": " << (r->failures.empty() ? "" : r->failures[0].error.message);
    const SensorResult& m = r->calibrations[0];
    EXPECT_EQ(m.method, "flight") << what;
    expect_truth_within(3, m, rec, what);
    const Mat3 want = sim::px4_body_from_compass(s);
    EXPECT_LT((m.calibration.frame.body_from_raw - want).cwiseAbs().maxCoeff(), 1e-6) << what << "\n" << m.calibration.frame.body_from_raw;
    EXPECT_EQ(m.calibration.frame.source.empty(), want == Mat3::Identity()) << what << ": " << m.calibration.frame.source;
    ASSERT_TRUE(m.heading) << what;
    EXPECT_LT(m.heading->after.rms_deg, 3) << what;
    ASSERT_TRUE(r->compasses) << what;
    for (const RotationCheck& rc : r->compasses->rotations) EXPECT_FALSE(rc.wrong) << what << ": " << rc.suggestion;
    // PX4: body = R·S·(raw + p·c − off), S and off of CAL_MAG0_* (written here from PX4's formula).
    const Registry reg = Registry::with_builtins();
    auto text = (*reg.exporter("px4"))->render(*r, {});
    ASSERT_TRUE(text) << text.error().message;
    auto p = parse_param_text(*text, "px4");
    ASSERT_TRUE(p);
    auto at = [&](const std::string& n) { return p->at("CAL_MAG0_" + n); };
    Mat3 S;
    S << at("XSCALE"), at("XODIAG"), at("YODIAG"), at("XODIAG"), at("YSCALE"), at("ZODIAG"), at("YODIAG"), at("ZODIAG"), at("ZSCALE");
    const Vec3 off(at("XOFF"), at("YOFF"), at("ZOFF")), c(at("XCOMP"), at("YCOMP"), at("ZCOMP"));
    const double amps = 20;
    for (const Sample& x : {rec.mag[100], rec.mag[5000]}) {
      const Vec3 fw = want * (S * (x.value + amps / 1000 * c - off));
      const Vec3 ours = want * (m.calibration.apply(x.value) + m.flight->per_unit * amps);
      EXPECT_LT((fw - ours).norm(), 1e-6) << what;
    }
  }
}

// Where the log does not say how PX4 turned a rotated compass, the flight fit refuses it with
// the reason: PX4 before 1.12 (the driver calibrated sensor_mag), or a device id in no
// CAL_MAGn_ID on a turned board (internal: the board's rotation; external: none). An unturned
// compass of PX4 1.11 is fitted, with the note that its readings were calibrated already.
TEST(FlightStage, AnUnknownPx4MountingIsRefusedWithTheReason) {
  struct Case {
    std::uint32_t version, slot_id;
    int rot, board_rot;
    std::string want;
  };
  for (const Case& k : {Case{0x010B02FFu, 0, 4, 0, "PX4 1.11.2: before 1.12"}, Case{0x010E00FFu, 4242, -1, 4, "is in no CAL_MAGn_ID"},
                        Case{0x010B02FFu, 0, 0, 0, ""}}) {
    sim::FlightSpec s;
    s.seed = 35;
    s.bank_deg = 35, s.pitch_deg = 12, s.soft_iron_zz = true;
    s.px4_version = k.version, s.px4_slot_id = k.slot_id, s.px4_mag_rot = k.rot, s.px4_board_rot = k.board_rot;
    sim::FlightRecording rec;
    const std::string path = write_flight(fmt::format("flight_unknown_{:x}_{}_{}.ulg", k.version, k.slot_id, k.rot + 1), s, &rec);
    auto r = run_mag(path, "flight");
    ASSERT_TRUE(r) << r.error().message;
    if (k.want.empty()) {
      ASSERT_EQ(r->calibrations.size(), 1u) << (r->failures.empty() ? "" : r->failures[0].error.message);
      const auto& w = r->calibrations[0].warnings;
      EXPECT_TRUE(std::any_of(w.begin(), w.end(), [](const std::string& x) { return x.find("calibrated sensor_mag in the driver") != std::string::npos; }));
      continue;
    }
    ASSERT_TRUE(r->calibrations.empty()) << k.want;
    ASSERT_EQ(r->failures.size(), 1u);
    EXPECT_NE(r->failures[0].error.message.find(k.want), std::string::npos) << r->failures[0].error.message;
  }
}

// A PX4 compass mounted otherwise than its CAL_MAG0_ROT says: the compass check finds the
// rotation that agrees with the WMM vector and suggests the CAL_MAG0_ROT of the mounting
// (relative to the rotation the firmware applies, so a wrong 2 for a true 4 gives 4).
TEST(FlightStage, AWronglySetPx4RotationIsFoundAndTheRightOneSuggested) {
  for (const auto& [mounted, logged] : {std::pair{2, 0}, std::pair{4, 2}, std::pair{0, 6}}) {
    sim::FlightSpec s;
    s.seed = 34;
    s.bank_deg = 35, s.pitch_deg = 12;
    s.px4_mag_rot = mounted, s.px4_mag_rot_logged = logged;
    sim::FlightRecording rec;
    const std::string path = write_flight(fmt::format("flight_wrongrot{}_{}.ulg", mounted, logged), s, &rec);
    auto r = run_mag(path);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_TRUE(r->compasses);
    ASSERT_EQ(r->compasses->rotations.size(), 1u);
    const RotationCheck& rc = r->compasses->rotations[0];
    const std::string what = fmt::format("mounted {} logged {}", mounted, logged);
    EXPECT_TRUE(rc.wrong) << what;
    EXPECT_EQ(rc.current_orient_id, logged) << what;
    ASSERT_TRUE(rc.suggested_orient_id) << what << ": " << rc.suggestion;
    EXPECT_EQ(*rc.suggested_orient_id, mounted) << what << ": " << rc.suggestion;
    EXPECT_NE(rc.suggestion.find(fmt::format("CAL_MAG0_ROT = {}", mounted)), std::string::npos) << rc.suggestion;
  }
}

// A firmware's compensation in the logged stream is undone with the current at each reading
// (interpolated), or left with a note when the log has no current.
TEST(FlightStage, UndoFirmwareTakesTheCompensationOut) {
  FirmwareCalibration fc;
  fc.firmware = Firmware::kArduPilot;
  fc.forward.M = Mat3::Identity() * 1.02;
  fc.forward.b = Vec3(0.01, -0.02, 0.03);
  fc.comp_source = "current";
  fc.comp_logged_per_unit = Vec3(0.004, -0.002, 0.006);
  Recording rec;
  rec.current = {{0, 10.0}, {1000000, 30.0}};
  const Vec3 raw(0.2, -0.1, 0.4);
  std::vector<Sample> s;
  for (std::int64_t t : {0LL, 250000LL, 1000000LL}) {
    const double amps = 10.0 + 20.0 * static_cast<double>(t) / 1e6;
    s.push_back(Sample{t, SensorId{SensorKind::kMag, 0}, fc.forward.apply(raw) + amps * fc.comp_logged_per_unit});
  }
  std::vector<std::string> notes;
  detail::undo_firmware(rec, fc, &s, &notes);
  for (const Sample& x : s) EXPECT_LT((x.value - raw).norm(), 1e-12) << x.t_us;
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("undone"), std::string::npos);
  rec.current.clear();
  notes.clear();
  detail::undo_firmware(rec, fc, &s, &notes);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("not undone"), std::string::npos);
}

TEST(FlightStage, AutoPicksTheFlightFitAndRecoversTheTruth) {
  sim::FlightSpec s;
  s.seed = 7;
  sim::FlightRecording rec;
  const std::string path = write_flight("flight_level.bin", s, &rec);
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  auto r = calibrate_input(reg, path, o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->calibrations.size(), 1u) << (r->failures.empty() ? "" : r->failures[0].error.message);
  const SensorResult& m = r->calibrations[0];
  EXPECT_EQ(m.method, "flight");
  EXPECT_NE(m.method_reason.find("only part of the sphere"), std::string::npos) << m.method_reason;
  ASSERT_TRUE(m.flight);
  EXPECT_EQ(m.flight->undetermined, std::vector<std::string>{"s_zz"});
  EXPECT_EQ(m.flight->interference_source, "current");
  EXPECT_NEAR(m.flight->lag_s, rec.truth.lag_s, 0.01);
  const std::vector<double> truth = rec.truth.params();
  const Calibration& c = m.calibration;
  ASSERT_EQ(c.params.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (c.sigma[i] == 0) continue;  // held
    EXPECT_LT(std::abs(c.params[i] - truth[i]), 3 * c.sigma[i]) << c.param_names[i] << " " << c.params[i] << " truth " << truth[i];
  }
}

TEST(FlightStage, MethodSphereKeepsTheRefusal) {
  sim::FlightSpec s;
  s.duration_s = 120;
  sim::FlightRecording rec;
  const std::string path = write_flight("flight_sphere.bin", s, &rec);
  Registry reg = Registry::with_builtins();
  PipelineOptions o;
  o.sensors = {SensorKind::kMag};
  o.mag_method = "sphere";
  auto r = calibrate_input(reg, path, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->calibrations.empty());
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_NE(r->failures[0].error.message.find("cover only part of the sphere"), std::string::npos);
}

// The stage's passes over every reading (firmware undone, magnitude residuals) in chunks on two
// threads give the one thread's figures (sums in another order: equal to rounding).
TEST(FlightStage, TwoThreadsGiveWhatOneGives) {
  sim::FlightSpec s;
  s.seed = 45, s.duration_s = 900;
  sim::FlightRecording rec;
  const std::string path = write_flight("flight_threads.bin", s, &rec);
  Registry reg = Registry::with_builtins();
  std::vector<SensorResult> got;
  for (unsigned threads : {1u, 2u}) {
    PipelineOptions o;
    o.sensors = {SensorKind::kMag};
    o.mag.solver_options.threads = threads;
    auto r = calibrate_input(reg, path, o);
    ASSERT_TRUE(r && r->calibrations.size() == 1u);
    got.push_back(r->calibrations[0]);
  }
  ASSERT_GT(got[0].before.n, 40000u);
  EXPECT_EQ(got[0].calibration.params, got[1].calibration.params);
  EXPECT_NEAR(got[0].before.rms, got[1].before.rms, 1e-12 * got[0].before.rms);
  EXPECT_NEAR(got[0].after.rms, got[1].after.rms, 1e-12 * got[0].after.rms);
  EXPECT_EQ(got[0].after.max, got[1].after.max);
  ASSERT_EQ(got[0].autopilot.has_value(), got[1].autopilot.has_value());
  if (got[0].autopilot) {
    EXPECT_NEAR(got[0].autopilot->rms, got[1].autopilot->rms, 1e-12 * got[0].autopilot->rms);
  }
}

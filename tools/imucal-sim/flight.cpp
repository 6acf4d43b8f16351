#include "flight.hpp"

#include <cmath>
#include <random>

#include "imucal/compass_check.hpp"
#include "imucal/flight_mag.hpp"

namespace imucal::sim {

std::vector<double> FlightTruth::params() const {
  return {b_gauss.x(), b_gauss.y(), b_gauss.z(), S(0, 0), S(1, 1), S(2, 2), S(0, 1), S(0, 2), S(1, 2),
          k_gauss_per_unit.x(), k_gauss_per_unit.y(), k_gauss_per_unit.z()};
}

namespace {

struct Motion {
  double roll_deg, pitch_deg, yaw_deg, current_a;
  double throttle() const { return current_a / 40.0; }  // a 40 A vehicle: 0.2 .. 0.7 in flight
  double u(const FlightSpec& s) const { return s.interference == "throttle" ? throttle() : current_a; }
};

// Legs of 12 s straight, then a full turn (alternating direction); throttle, and so current,
// rises in the turns and swings slowly along the legs.
Motion motion_at(const FlightSpec& s, double t) {
  const double turn_s = 360.0 / s.turn_rate_deg_s, cycle_s = 12.0 + turn_s;
  const int n = static_cast<int>(std::floor(t / cycle_s));
  const double in = t - n * cycle_s;
  const double dir = n % 2 == 0 ? 1.0 : -1.0;
  const double turning = in > 12.0 ? 1.0 : 0.0;
  // A slow drift along the legs so that they do not all keep one heading.
  const double yaw = 2.0 * t + dir * std::max(0.0, in - 12.0) * s.turn_rate_deg_s;
  // Bank eases in and out of the turn (no step in roll rate).
  const double ease = turning * std::sin(M_PI * (in - 12.0) / turn_s);
  const double roll = dir * s.bank_deg * ease + 0.3 * s.bank_deg * std::sin(2 * M_PI * t / 7.3);
  const double pitch = s.pitch_deg * std::sin(2 * M_PI * t / 11.0);
  const double current = 14.0 + s.load_swing * (6.0 * std::sin(2 * M_PI * t / 37.0) + 8.0 * ease);
  return {roll, pitch, std::fmod(yaw + 3600.0, 360.0), current};
}

FlightTruth random_truth(const FlightSpec& s, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  FlightTruth t;
  t.b_gauss = Vec3(0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng));
  t.S(0, 0) = 0.06 * u(rng), t.S(1, 1) = 0.06 * u(rng);
  t.S(0, 1) = t.S(1, 0) = 0.03 * u(rng);
  t.S(0, 2) = t.S(2, 0) = 0.03 * u(rng);
  t.S(1, 2) = t.S(2, 1) = 0.03 * u(rng);
  if (s.soft_iron_zz || s.vehicle_seed != 0) t.S(2, 2) = 0.06 * u(rng);  // a vehicle's iron does not depend on how it flies
  // Per unit throttle 40 times per ampere: the same field at the same load.
  const double per = s.interference == "throttle" ? 40.0 : 1.0;
  t.k_gauss_per_unit = per * Vec3(0.002 * u(rng), 0.002 * u(rng), 0.003 * u(rng));
  t.lag_s = 0.02 + 0.08 * (u(rng) + 1) / 2;
  return t;
}

}  // namespace

Mat3 px4_body_from_compass(const FlightSpec& s) {
  const SensorRotation* r = ardupilot_rotation(s.px4_mag_rot >= 0 ? s.px4_mag_rot : s.px4_board_rot);
  const Vec3 o = s.px4_board_off_deg * (M_PI / 180);
  const Mat3 trim = (Eigen::AngleAxisd(o.z(), Vec3::UnitZ()) * Eigen::AngleAxisd(o.y(), Vec3::UnitY()) * Eigen::AngleAxisd(o.x(), Vec3::UnitX()))
                        .toRotationMatrix();
  return trim * (r ? r->matrix() : Mat3::Identity());
}

FlightRecording simulate_flight(const FlightSpec& s) {
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  FlightRecording r;
  if (s.vehicle_seed != 0) {
    std::mt19937 vehicle(s.vehicle_seed);
    r.truth = random_truth(s, vehicle);
  } else {
    r.truth = random_truth(s, rng);
  }
  r.mag_device_id = s.mag_device_id;
  r.throttle_log = s.throttle_log;
  r.px4_mag_rot = s.px4_mag_rot;
  r.px4_board_rot = s.px4_board_rot;
  r.px4_mag_rot_logged = s.px4_mag_rot_logged;
  r.px4_version = s.px4_version;
  r.px4_slot_id = s.px4_slot_id;
  r.px4_board_off_deg = s.px4_board_off_deg;
  const Mat3 compass_from_body = px4_body_from_compass(s).transpose();
  r.attitude_messages = s.attitude_messages;
  r.wrong_yaw_deg = s.wrong_yaw_deg;
  r.field_ned_gauss = s.field_ned_gauss;
  const Mat3 Minv = (Mat3::Identity() + r.truth.S).inverse();
  const auto n_mag = static_cast<std::size_t>(s.duration_s * s.mag_hz);
  for (std::size_t i = 0; i < n_mag; ++i) {
    const double t = 1.0 + static_cast<double>(i) / s.mag_hz;  // stamp
    const Motion m = motion_at(s, t - r.truth.lag_s);           // measured lag earlier
    const Vec3 body = attitude_from_euler_deg(m.roll_deg, m.pitch_deg, m.yaw_deg).conjugate() * s.field_ned_gauss;
    const Vec3 noise(g(rng), g(rng), g(rng));
    // The first compass's errors are in its own axes (the truth is given there).
    const Vec3 raw = Minv * (compass_from_body * body - r.truth.k_gauss_per_unit * m.u(s)) - r.truth.b_gauss + s.mag_noise_gauss * noise;
    r.mag.push_back(Sample{static_cast<std::int64_t>(std::llround(t * 1e6)), SensorId{SensorKind::kMag, 0}, raw});
  }
  // Further compasses from their own generator, so the first one's data do not change.
  for (int c = 1; c < s.compasses; ++c) {
    std::mt19937 rc(s.seed * 1000003u + static_cast<std::uint32_t>(c));
    ExtraCompass x;
    std::mt19937 vc(s.vehicle_seed * 1000003u + static_cast<std::uint32_t>(c));
    x.truth = random_truth(s, s.vehicle_seed != 0 ? vc : rc);
    x.rotation_id = c == 1 ? s.second_rotation_id : 0;
    const SensorRotation* rot = ardupilot_rotation(x.rotation_id);
    const Mat3 Rt = rot ? Mat3(rot->matrix().transpose()) : Mat3::Identity();
    const Mat3 Mi = (Mat3::Identity() + x.truth.S).inverse();
    for (const Sample& first : r.mag) {
      const double t = static_cast<double>(first.t_us) * 1e-6;
      const Motion m = motion_at(s, t - x.truth.lag_s);
      const Vec3 body = attitude_from_euler_deg(m.roll_deg, m.pitch_deg, m.yaw_deg).conjugate() * s.field_ned_gauss;
      const Vec3 noise(g(rc), g(rc), g(rc));
      const Vec3 reading = Mi * (body - x.truth.k_gauss_per_unit * m.u(s)) - x.truth.b_gauss + s.mag_noise_gauss * noise;
      x.mag.push_back(Sample{first.t_us, SensorId{SensorKind::kMag, c}, Rt * reading});
    }
    r.more.push_back(std::move(x));
  }
  const auto n_att = static_cast<std::size_t>((s.duration_s + 2.0) * s.att_hz);
  for (std::size_t i = 0; i < n_att; ++i) {
    const double t = static_cast<double>(i) / s.att_hz;
    const Motion m = motion_at(s, t);
    const double rd = m.roll_deg + s.att_noise_deg * g(rng), pd = m.pitch_deg + s.att_noise_deg * g(rng),
                 yd = m.yaw_deg + s.att_noise_deg * g(rng);
    const std::int64_t t_us = std::llround(t * 1e6);
    r.attitude.push_back(AttitudeSample{t_us, attitude_from_euler_deg(rd, pd, yd), "sim"});
    r.roll_deg.push_back(rd), r.pitch_deg.push_back(pd), r.yaw_deg.push_back(std::fmod(yd + 360.0, 360.0));
  }
  const auto n_cur = static_cast<std::size_t>((s.duration_s + 2.0) * s.current_hz);
  for (std::size_t i = 0; i < n_cur; ++i) {
    const double t = static_cast<double>(i) / s.current_hz;
    const Motion m = motion_at(s, t);
    if (s.interference != "throttle") r.current.push_back(CurrentSample{std::llround(t * 1e6), m.current_a});
    r.throttle.push_back(ThrottleSample{std::llround(t * 1e6), m.throttle()});
  }
  return r;
}

}  // namespace imucal::sim

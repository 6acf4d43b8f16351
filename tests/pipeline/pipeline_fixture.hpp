#pragma once
// Inputs with known truth for the stage tests: simulated recordings (imucal-sim's physics), as
// streams or written as CSV, and a run ready for a stage.

#include <string>
#include <vector>

#include "imucal/imucal.hpp"
#include "simulate.hpp"
#include "support/test_util.hpp"

namespace imucal::test {

struct Streams {
  std::vector<Sample> acc, gyr, mag;
};

inline Streams split_streams(const std::vector<Sample>& all) {
  Streams s;
  for (const Sample& x : all)
    (x.id.kind == SensorKind::kAccel ? s.acc : x.id.kind == SensorKind::kGyro ? s.gyr : s.mag).push_back(x);
  return s;
}

/// The simulated course session of `truth` (10 poses of 4 s, then a 60 s tumble), seed `seed`.
inline Streams course_session(const sim::Truth& truth, std::uint32_t seed = 1) {
  sim::RecordingOptions o;
  o.seed = seed;
  return split_streams(sim::simulate_recording(truth, sim::course_directions(), o));
}

/// The same with 24 poses spread over the sphere (determines a full misalignment model).
inline Streams sphere_session(const sim::Truth& truth, std::uint32_t seed = 1) {
  sim::RecordingOptions o;
  o.seed = seed;
  return split_streams(sim::simulate_recording(truth, sim::sphere_directions(24), o));
}

/// Never still: the reading turns about z at 1 rad/s, and the gyro says so.
inline void keep_turning(Streams* s) {
  for (Sample& x : s->acc) {
    const double t = static_cast<double>(x.t_us) * 1e-6;
    x.value = Vec3(9.8 * std::cos(t), 9.8 * std::sin(t), 0.5);
  }
  for (Sample& x : s->gyr) x.value = Vec3(0, 0, 1);
}

/// The streams as imucal CSV (t in s, full precision), one row per accelerometer sample.
inline std::string csv_text(const Streams& s) {
  std::string out = "t,ax,ay,az,gx,gy,gz,mx,my,mz\n";
  char line[512];
  for (std::size_t i = 0; i < s.acc.size(); ++i) {
    const Vec3 &a = s.acc[i].value, &g = s.gyr[i].value, &m = s.mag[i].value;
    std::snprintf(line, sizeof line, "%.6f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", s.acc[i].t_us * 1e-6, a.x(), a.y(),
                  a.z(), g.x(), g.y(), g.z(), m.x(), m.y(), m.z());
    out += line;
  }
  return out;
}

inline std::string write_csv(const std::string& name, const Streams& s) {
  const std::string path = tmp_path(name);
  write_text(path, csv_text(s));
  return path;
}

/// A run over `streams` as the read stage would leave it (no reader).
inline PipelineRun run_of(const Registry& registry, const Streams& s, PipelineOptions o = {}) {
  PipelineRun run;
  run.registry = &registry;
  run.options = std::move(o);
  run.result.input = "(test)";
  run.result.format = "test";
  if (!s.acc.empty()) run.recording.streams[stream_key(SensorId{SensorKind::kAccel, 0})] = s.acc;
  if (!s.gyr.empty()) run.recording.streams[stream_key(SensorId{SensorKind::kGyro, 0})] = s.gyr;
  if (!s.mag.empty()) run.recording.streams[stream_key(SensorId{SensorKind::kMag, 0})] = s.mag;
  return run;
}

/// Largest |a - b| over M and b.
inline double affine_diff(const Affine& a, const Affine& b) {
  return std::max((a.M - b.M).cwiseAbs().maxCoeff(), (a.b - b.b).cwiseAbs().maxCoeff());
}

}  // namespace imucal::test

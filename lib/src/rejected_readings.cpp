#include "imucal/rejected_readings.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace imucal {

double impossible_limit(SensorKind kind, std::string_view unit) {
  if (kind == SensorKind::kAccel && unit == "m/s^2") return 1e4;
  if (kind == SensorKind::kGyro && unit == "rad/s") return 1e3;
  if (kind == SensorKind::kMag && unit == "gauss") return 1e2;
  return 2147483648.0;  // counts, or a unit imucal cannot judge
}

namespace {

// Removes the values beyond r->limit from v (order kept); returns the first one removed.
template <class T, class Value>
std::optional<T> remove_impossible(std::vector<T>* v, Value value, RejectedReadings* r) {
  r->of = v->size();
  auto impossible = [&](const T& x) { return is_impossible(value(x), r->limit); };
  const auto first = std::find_if(v->begin(), v->end(), impossible);
  if (first == v->end()) return std::nullopt;
  const T first_copy = *first;
  r->first_index = static_cast<std::size_t>(first - v->begin());
  r->first_value = value(first_copy);
  const auto end = std::remove_if(first, v->end(), impossible);
  r->count = static_cast<std::size_t>(v->end() - end);
  v->erase(end, v->end());
  return first_copy;
}

}  // namespace

RejectedReadings reject_impossible_readings(std::vector<Sample>* samples, SensorKind kind, std::string_view unit) {
  RejectedReadings r;
  r.sensor = samples->empty() ? SensorId{kind, 0} : samples->front().id;
  r.limit = impossible_limit(kind, unit);
  r.unit = std::string(unit);
  if (auto f = remove_impossible(samples, [](const Sample& s) -> const Vec3& { return s.value; }, &r)) r.first_t_us = f->t_us;
  return r;
}

RejectedReadings reject_impossible_readings(std::vector<Vec3>* values, SensorId id, std::string_view unit) {
  RejectedReadings r;
  r.sensor = id;
  r.limit = impossible_limit(id.kind, unit);
  r.unit = std::string(unit);
  r.timed = false;
  remove_impossible(values, [](const Vec3& v) -> const Vec3& { return v; }, &r);
  return r;
}

std::string RejectedReadings::message() const {
  const char* what = sensor.kind == SensorKind::kAccel ? "accelerometer" : sensor.kind == SensorKind::kGyro ? "gyro" : "magnetometer";
  const std::string where = timed ? fmt::format("t = {:.3f} s", static_cast<double>(first_t_us) * 1e-6)
                                  : fmt::format("reading {}", first_index + 1);
  return fmt::format("{} impossible reading{} of {} rejected (a component beyond ±{:g} {} or not finite, more than any {} "
                     "measures; first at {}: {:.4g}, {:.4g}, {:.4g})",
                     count, count == 1 ? "" : "s", of, limit, unit, what, where, first_value.x(), first_value.y(),
                     first_value.z());
}

}  // namespace imucal

#include "imucal/rejected_readings.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "detail/robust_stats.hpp"

namespace imucal {

double impossible_limit(SensorKind kind, std::string_view unit) {
  const Unit u = unit_from_string(unit);
  if (kind == SensorKind::kAccel && u == Unit::kMps2) return 1e4;
  if (kind == SensorKind::kGyro && u == Unit::kRadps) return 1e3;
  if (kind == SensorKind::kMag && u == Unit::kGauss) return 1e2;
  return 2147483648.0;  // counts, or a unit imucal cannot judge
}

namespace {

template <class T, class Value>
std::string effective_unit_of(std::span<const T> v, SensorKind kind, std::string_view unit, Value value) {
  const double si_max = kind == SensorKind::kAccel ? 50 : kind == SensorKind::kGyro ? 100 : 20;
  if (!is_si(unit_from_string(unit)) || v.empty()) return std::string(unit);
  std::vector<double> n;
  for (std::size_t i = 0; i < v.size(); i += detail::subsample_stride(v.size(), 1000)) {
    const double x = value(v[i]).norm();
    if (std::isfinite(x)) n.push_back(x);
  }
  if (n.empty()) return std::string(unit);
  return std::string(detail::median_inplace(n) > si_max ? to_string(Unit::kCounts) : unit);
}

const Vec3& value_of(const Sample& s) { return s.value; }
const Vec3& value_of(const Vec3& v) { return v; }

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

std::string effective_unit(std::span<const Sample> samples, SensorKind kind, std::string_view unit) {
  return effective_unit_of(samples, kind, unit, [](const Sample& s) -> const Vec3& { return value_of(s); });
}

std::string effective_unit(std::span<const Vec3> values, SensorKind kind, std::string_view unit) {
  return effective_unit_of(values, kind, unit, [](const Vec3& v) -> const Vec3& { return value_of(v); });
}

RejectedReadings reject_impossible_readings(std::vector<Sample>* samples, SensorKind kind, std::string_view unit) {
  RejectedReadings r;
  r.sensor = samples->empty() ? SensorId{kind, 0} : samples->front().id;
  r.unit = effective_unit(*samples, kind, unit);
  r.limit = impossible_limit(kind, r.unit);
  if (auto f = remove_impossible(samples, [](const Sample& s) -> const Vec3& { return s.value; }, &r)) r.first_t_us = f->t_us;
  return r;
}

RejectedReadings reject_impossible_readings(std::vector<Vec3>* values, SensorId id, std::string_view unit) {
  RejectedReadings r;
  r.sensor = id;
  r.unit = effective_unit(*values, id.kind, unit);
  r.limit = impossible_limit(id.kind, r.unit);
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

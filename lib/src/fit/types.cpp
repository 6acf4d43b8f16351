#include "imucal/types.hpp"

namespace imucal {

std::string_view to_string(SensorKind kind) {
  switch (kind) {
    case SensorKind::kAccel: return "accel";
    case SensorKind::kGyro: return "gyro";
    case SensorKind::kMag: return "mag";
  }
  return "unknown";
}

std::optional<SensorKind> sensor_kind_from_string(std::string_view name) {
  if (name == "accel" || name == "acc") return SensorKind::kAccel;
  if (name == "gyro") return SensorKind::kGyro;
  if (name == "mag") return SensorKind::kMag;
  return std::nullopt;
}

std::string_view to_string(Unit unit) {
  switch (unit) {
    case Unit::kMps2: return "m/s^2";
    case Unit::kRadps: return "rad/s";
    case Unit::kGauss: return "gauss";
    case Unit::kCounts: return "counts";
    case Unit::kOther: break;
  }
  return "";
}

Unit unit_from_string(std::string_view name) {
  for (Unit u : {Unit::kMps2, Unit::kRadps, Unit::kGauss, Unit::kCounts})
    if (name == to_string(u)) return u;
  return Unit::kOther;
}

}  // namespace imucal

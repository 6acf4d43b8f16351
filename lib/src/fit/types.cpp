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

}  // namespace imucal

// ArduPilot's INS_TCALn parameters read from a parameter set, and the correction it applied to
// logged IMU readings added back (the data are then as if the correction had been off).
#include <fmt/format.h>

#include "imucal/pipeline.hpp"
#include "thermal/thermal_parts.hpp"

namespace imucal::detail {

std::optional<ArduPilotTcal> ardupilot_tcal(const ParamSet& p, int imu) {
  const std::string pre = fmt::format("INS_TCAL{}_", imu + 1);
  auto get = [&](const std::string& k, double def) {
    auto it = p.find(pre + k);
    return it == p.end() ? def : it->second;
  };
  if (get("ENABLE", 0) != 1) return std::nullopt;  // 2 = learning: nothing applied yet
  ArduPilotTcal t;
  t.tmin_degc = get("TMIN", 0);
  t.tmax_degc = get("TMAX", 0);
  const char* axes = "XYZ";
  for (int k = 0; k < 3; ++k)
    for (int a = 0; a < 3; ++a) {
      t.accel_coeff(a, k) = get(fmt::format("ACC{}_{}", k + 1, axes[a]), 0) * 1e-6;
      t.gyro_coeff(a, k) = get(fmt::format("GYR{}_{}", k + 1, axes[a]), 0) * 1e-6;
    }
  return t;
}

double ardupilot_cal_temp(const ParamSet& p, SensorKind kind, int imu) {
  const std::string k = fmt::format("INS_{}{}_CALTEMP", kind == SensorKind::kAccel ? "ACC" : "GYR", imu + 1);
  auto it = p.find(k);
  return it == p.end() ? -300.0 : it->second;  // the firmware's "never calibrated"
}

}  // namespace imucal::detail

namespace imucal::stages {

void undo_thermal_correction(PipelineRun& run) {
  Recording& rec = run.recording;
  if (rec.firmware_kind() != Firmware::kArduPilot) return;
  for (auto& [key, samples] : rec.streams) {
    const SensorKind kind = static_cast<SensorKind>(key.first);
    if (kind != SensorKind::kAccel && kind != SensorKind::kGyro) continue;
    auto info = rec.info.find(key);
    if (info == rec.info.end() || !info->second.calibrated) continue;
    const SensorId id{kind, key.second};
    const int slot = log_slot(rec, info->second);
    const auto tcal = detail::ardupilot_tcal(rec.params, slot);
    if (!tcal) continue;
    const std::string name = fmt::format("{} ({})", sensor_name(id), info->second.source);
    const std::vector<TemperatureReading>& temps = rec.temperature(id);
    auto fc = firmware_calibration(rec.params, SensorId{kind, slot});
    if (temps.empty() || !fc) {
      run.result.warnings.push_back(fmt::format("{}: INS_TCAL{}_ENABLE is set but {}: the temperature correction is not undone",
                                                name, slot + 1, temps.empty() ? "the log has no IMU temperature" : fc.error().message));
      continue;
    }
    const Eigen::Matrix3d& c = kind == SensorKind::kAccel ? tcal->accel_coeff : tcal->gyro_coeff;
    const double cal_temp = detail::ardupilot_cal_temp(rec.params, kind, slot);
    detail::TemperatureCursor cursor(temps);
    for (Sample& s : samples) {
      const Vec3 raw = fc->to_raw(s.value) + tcal->correction(c, cursor.at(s.t_us), cal_temp);
      s.value = fc->forward.apply(raw);
    }
    run.result.warnings.push_back(fmt::format("{}: the log's INS_TCAL{} temperature correction ({:.1f} to {:.1f} degC) was undone "
                                              "with the logged IMU temperature",
                                              name, slot + 1, tcal->tmin_degc, tcal->tmax_degc));
  }
}

}  // namespace imucal::stages

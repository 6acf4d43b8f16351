#pragma once
// Pieces the thermal stage and the decalibration share.

#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "imucal/firmware_params.hpp"
#include "imucal/thermal.hpp"

namespace imucal::detail {

/// b − a in µs as a double: log times may span the whole int64 range, whose difference would overflow.
inline double us_between(std::int64_t a, std::int64_t b) { return static_cast<double>(b) - static_cast<double>(a); }

/// INS_TCAL{imu+1}_* when ENABLE is 1 (the correction the firmware applies), else nullopt.
std::optional<ArduPilotTcal> ardupilot_tcal(const ParamSet& params, int imu);
/// INS_ACCn_CALTEMP / INS_GYRn_CALTEMP: the temperature the offsets were found at (-300: never).
double ardupilot_cal_temp(const ParamSet& params, SensorKind kind, int imu);

/// The still parts of a warm-up (one-second windows as quiet as a resting sensor, no jump).
struct WarmupStill {
  std::vector<std::pair<std::int64_t, std::int64_t>> spans_us;
  double fraction = 0;  ///< of the accelerometer stream's time
};
WarmupStill warmup_still_spans(std::span<const Sample> accel, std::span<const Sample> gyro);

/// temperature_at() for times that only go forward (a moving index instead of a search).
class TemperatureCursor {
 public:
  explicit TemperatureCursor(const std::vector<TemperatureReading>& r) : r_(r) {}
  double at(std::int64_t t_us) {
    if (r_.empty()) return 0;
    while (i_ + 1 < r_.size() && r_[i_ + 1].t_us <= t_us) ++i_;
    if (i_ + 1 >= r_.size() || t_us <= r_[i_].t_us) return r_[i_].temp_degc;
    const TemperatureReading &a = r_[i_], &b = r_[i_ + 1];
    const double f = us_between(a.t_us, t_us) / us_between(a.t_us, b.t_us);
    return a.temp_degc + f * (b.temp_degc - a.temp_degc);
  }

 private:
  const std::vector<TemperatureReading>& r_;
  std::size_t i_ = 0;
};

}  // namespace imucal::detail

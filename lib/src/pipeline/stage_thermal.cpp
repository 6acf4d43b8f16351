// Stage thermal: each accelerometer's, gyro's and barometer's offset against its chip's
// temperature, from the still parts of the recording, when it is a still warm-up (auto) or
// when asked. Readings are first put in the frame the firmware corrects (its calibration undone).

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <tuple>

#include "imucal/device_slot.hpp"
#include "imucal/pipeline.hpp"
#include "thermal/thermal_parts.hpp"

namespace imucal::stages {

namespace {

using StillSpans = detail::WarmupStill;

StillSpans still_spans(const PipelineRun& run, int instance) {
  return detail::warmup_still_spans(run.recording.stream(SensorId{SensorKind::kAccel, instance}),
                                    run.recording.stream(SensorId{SensorKind::kGyro, instance}));
}

// The raw reading's frame: the firmware calibration undone when the stream carries one.
std::optional<FirmwareCalibration> raw_frame(const PipelineRun& run, SensorId id) {
  if (const FirmwareCalibration* fc = run.decal_of(id)) return *fc;
  auto it = run.recording.info.find(stream_key(id));
  if (it == run.recording.info.end() || !it->second.calibrated) return std::nullopt;
  auto fc = firmware_calibration(run.recording.params, SensorId{id.kind, log_slot(run.recording, it->second)});
  if (!fc) return std::nullopt;
  return *fc;
}

// Block means of the samples inside the still spans, each block_s long.
template <class Value>
std::vector<ThermalBlock> blocks_in(const std::vector<std::pair<std::int64_t, std::int64_t>>& spans, std::size_t n,
                                    std::int64_t t0_us, double block_s, Value&& value_at) {
  std::vector<ThermalBlock> out;
  const auto block_us = static_cast<std::int64_t>(block_s * 1e6);
  std::size_t i = 0;
  for (std::size_t span = 0; span < spans.size(); ++span) {
    const auto [b, e] = spans[span];
    const std::size_t first_block = out.size();
    while (i < n && std::get<0>(value_at(i)) < b) ++i;
    ThermalBlock cur;
    cur.group = static_cast<int>(span);
    std::int64_t start = -1;
    double sum_t = 0;
    for (; i < n && std::get<0>(value_at(i)) <= e; ++i) {
      const auto [t_us, v, temp] = value_at(i);
      if (start < 0) start = t_us;
      if (detail::us_between(start, t_us) >= static_cast<double>(block_us)) {
        if (cur.samples) out.push_back(cur);
        cur = ThermalBlock{};
        cur.group = static_cast<int>(span);
        start = t_us, sum_t = 0;
      }
      cur.mean += (v - cur.mean) / static_cast<double>(++cur.samples);
      sum_t += temp;
      cur.temp_degc = sum_t / static_cast<double>(cur.samples);
      cur.t_s = detail::us_between(t0_us, start) * 1e-6 + block_s / 2;
    }
    // A short last piece of a span is noisier than the rest: kept only when at least half a block.
    if (cur.samples && (out.size() == first_block || static_cast<double>(cur.samples) >= 0.5 * static_cast<double>(out.back().samples)))
      out.push_back(cur);
  }
  return out;
}

// Accelerometer blocks: each still span is its own orientation (whatever moved the board between
// two spans may have tilted it by a fraction of a degree, which reads like a thermal offset), the
// groups numbered 0.. in order.
void group_by_span(std::vector<ThermalBlock>* blocks, int* groups) {
  int last = -1, next = -1;
  for (ThermalBlock& b : *blocks) {
    if (b.group != last) last = b.group, ++next;
    b.group = next;
  }
  *groups = next + 1;
}

// Where the accelerometer's existing calibration was made: the offset is zero there.
std::pair<std::optional<double>, std::string> accel_zero(const Recording& rec, int slot) {
  for (const std::string& k : {fmt::format("CAL_ACC{}_TEMP", slot), fmt::format("INS_ACC{}_CALTEMP", slot + 1)}) {
    auto it = rec.params.find(k);
    if (it != rec.params.end() && it->second > -100 && it->second < 150) return {it->second, k};
  }
  return {std::nullopt, "mid-range"};
}

void finish(ThermalResult& r, double duration_s, double still_fraction) {
  r.duration_s = duration_s;
  r.still_fraction = still_fraction;
  for (const ThermalBlock& b : r.blocks) r.samples += b.samples;
  r.change.setZero();
  for (int a = 0; a < r.poly.axes(); ++a) {
    double lo = 1e300, hi = -1e300;
    for (int k = 0; k <= 50; ++k) {
      const double v = r.poly.offset(a, r.poly.tmin_degc + (r.poly.tmax_degc - r.poly.tmin_degc) * k / 50.0);
      lo = std::min(lo, v), hi = std::max(hi, v);
    }
    r.change(a) = hi - lo;
  }
}

void fit_imu(PipelineRun& run, SensorId id, const StillSpans& still) {
  const Recording& rec = run.recording;
  const std::vector<Sample>& v = rec.stream(id);
  const std::vector<TemperatureReading>& temps = rec.temperature(id);
  const std::string name = sensor_name(id);
  if (v.size() < 10 || temps.empty()) return;
  const ThermalTaskOptions& o = run.options.thermal;
  const auto fc = raw_frame(run, id);
  detail::TemperatureCursor cursor(temps);
  auto at = [&](std::size_t i) {
    const Sample& s = v[i];
    return std::tuple<std::int64_t, Vec3, double>(s.t_us, fc ? fc->to_raw(s.value) : s.value, cursor.at(s.t_us));
  };
  std::vector<ThermalBlock> blocks = blocks_in(still.spans_us, v.size(), v.front().t_us, o.block_s,
                                               [&](std::size_t i) { return at(i); });
  const bool accel = id.kind == SensorKind::kAccel;
  int groups = 1;
  if (accel) group_by_span(&blocks, &groups);
  else for (ThermalBlock& b : blocks) b.group = 0;
  auto info = rec.info.find(stream_key(id));
  const int slot = info == rec.info.end() ? id.instance : log_slot(rec, info->second);
  auto [zero_at, zero_source] = accel ? accel_zero(rec, slot) : std::pair<std::optional<double>, std::string>{std::nullopt, "bias"};
  auto fit = fit_thermal_blocks(blocks, 3, o.imu_order, accel, o.min_span_degc, zero_at);
  if (!fit) {
    run.result.thermal_refused.push_back({name, fit.error().message});
    return;
  }
  ThermalResult r = std::move(*fit);
  r.sensor = accel ? ThermalSensor::kAccel : ThermalSensor::kGyro;
  r.instance = id.instance;
  r.device_id = info == rec.info.end() ? 0 : info->second.device_id;
  r.unit = accel ? "m/s^2" : "rad/s";
  r.zero_at_degc = zero_at.value_or(r.poly.tref_degc);
  r.zero_at_source = zero_source;
  if (fc) r.notes.push_back(fmt::format("The firmware's calibration ({}) was undone first: the offsets are in the sensor frame "
                                        "it corrects", to_string(fc->firmware)));
  finish(r, detail::us_between(v.front().t_us, v.back().t_us) * 1e-6, still.fraction);
  run.result.thermal.push_back(std::move(r));
}

void fit_baro(PipelineRun& run, int instance, const std::vector<BaroReading>& v, const StillSpans& still) {
  const ThermalTaskOptions& o = run.options.thermal;
  const std::string name = "baro" + std::to_string(instance);
  if (v.size() < 10) return;
  // Without an accelerometer to say the board was still, every reading counts.
  const auto spans = still.spans_us.empty() ? std::vector<std::pair<std::int64_t, std::int64_t>>{{v.front().t_us, v.back().t_us}}
                                            : still.spans_us;
  auto blocks = blocks_in(spans, v.size(), v.front().t_us, o.block_s, [&](std::size_t i) {
    return std::tuple<std::int64_t, Vec3, double>(v[i].t_us, Vec3(v[i].pressure_pa, 0, 0), v[i].temp_degc);
  });
  for (ThermalBlock& b : blocks) b.group = 0;
  auto fit = fit_thermal_blocks(blocks, 1, o.baro_order, false, o.min_span_degc, std::nullopt);
  if (!fit) {
    run.result.thermal_refused.push_back({name, fit.error().message});
    return;
  }
  ThermalResult r = std::move(*fit);
  // The pressure at TREF is the weather, not an offset: the correction is zero there.
  r.poly.coeff(0, 0) = 0;
  r.sigma(0, 0) = 0;
  r.sensor = ThermalSensor::kBaro;
  r.instance = instance;
  r.device_id = v.front().device_id;
  r.unit = "Pa";
  r.zero_at_degc = r.poly.tref_degc;
  r.zero_at_source = "mid-range";
  r.notes.push_back("The barometer must stay at one height and the room's pressure must not change during the warm-up");
  finish(r, detail::us_between(v.front().t_us, v.back().t_us) * 1e-6, still.spans_us.empty() ? 1.0 : still.fraction);
  run.result.thermal.push_back(std::move(r));
}

// Auto: the recording warms up by auto_span_degc while still for most of its time.
std::optional<std::string> still_warm_up(const PipelineRun& run, const std::map<int, StillSpans>& still) {
  const ThermalTaskOptions& o = run.options.thermal;
  for (const auto& [key, temps] : run.recording.temperatures) {
    if (temps.size() < 2) continue;
    auto [lo, hi] = std::minmax_element(temps.begin(), temps.end(),
                                        [](const TemperatureReading& a, const TemperatureReading& b) { return a.temp_degc < b.temp_degc; });
    auto s = still.find(key.second);
    const double fraction = s == still.end() ? 0 : s->second.fraction;
    if (hi->temp_degc - lo->temp_degc >= o.auto_span_degc && fraction >= o.auto_still_fraction)
      return fmt::format("a still warm-up: {} from {:.1f} to {:.1f} degC, still {:.0f} % of the time",
                         sensor_name(temps.front().id), lo->temp_degc, hi->temp_degc, 100 * fraction);
  }
  return std::nullopt;
}

}  // namespace

void thermal(PipelineRun& run) {
  const ThermalTaskOptions& o = run.options.thermal;
  if (o.mode == ThermalTaskOptions::Mode::kOff || !run.options.keep_samples) return;
  const Recording& rec = run.recording;
  if (rec.temperatures.empty() && rec.baros.empty()) {
    if (o.mode == ThermalTaskOptions::Mode::kOn)
      run.result.thermal_refused.push_back({"all", "the input carries no sensor temperature (ULog sensor_accel/sensor_gyro/"
                                                   "sensor_baro temperature, DataFlash IMU T or BARO Temp)"});
    return;
  }
  std::map<int, StillSpans> still;
  for (const auto& [key, samples] : rec.streams)
    if (key.first == static_cast<int>(SensorKind::kAccel)) still[key.second] = still_spans(run, key.second);
  const auto warm_up = still_warm_up(run, still);
  if (o.mode == ThermalTaskOptions::Mode::kAuto && !warm_up) return;
  run.result.thermal_reason = warm_up ? *warm_up : std::string("asked for (--thermal on)");
  for (const auto& [key, temps] : rec.temperatures) {
    (void)temps;
    const SensorId id{static_cast<SensorKind>(key.first), key.second};
    fit_imu(run, id, still[key.second]);
    // The other sensor of the chip shares these readings when it logs none of its own.
    const SensorId other{id.kind == SensorKind::kAccel ? SensorKind::kGyro : SensorKind::kAccel, id.instance};
    if (!rec.temperatures.count(stream_key(other))) fit_imu(run, other, still[key.second]);
  }
  for (const auto& [instance, v] : rec.baros) fit_baro(run, instance, v, still.count(0) ? still[0] : StillSpans{});
  // A warm-up holds one orientation: the sphere fits cannot run on it unless asked for by name.
  if (warm_up && run.options.sensors.empty()) {
    for (SensorPlan& p : run.plans) {
      if (p.failed) continue;
      p.reported = false;
      p.failed = true;
      p.failure = "a still warm-up";
    }
    run.result.warnings.push_back("this input is " + *warm_up +
                                  ": thermal compensation only (name --sensors to try the pose and tumble fits on it as well)");
  }
}

}  // namespace imucal::stages

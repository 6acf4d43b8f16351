#include "plugins/exporters/px4_params/px4_params.hpp"

#include <Eigen/LU>
#include <fmt/format.h>
#include <memory>

#include "imucal/input_result.hpp"
#include "imucal/registry.hpp"
#include "plugins/exporters/param_common.hpp"

namespace imucal {
namespace {

// CAL_GYROn_{X,Y,Z}OFF (rad/s, subtracted) and CAL_GYROn_ID.
Expected<std::string> gyro_lines(const SensorResult& s, const ExportOptions& o, std::set<std::string>* slots) {
  std::string dropped;
  auto off = detail::gyro_offsets(s, o, "PX4", &dropped);
  if (!off) return off.error();
  const detail::SlotChoice slot = detail::export_slot(s, Firmware::kPx4);
  if (slot.slot < 0 || slot.slot > 3) return make_error(ErrorCode::kUnsupported, "PX4 has calibration slots 0..3 only");
  const std::string pre = "CAL_GYRO" + std::to_string(slot.slot) + "_";
  if (!slots->insert(pre).second)
    return make_error(ErrorCode::kUnsupported, "two calibrations for the same PX4 slot " + pre + "*: export them one at a time");
  std::string out;
  if (!dropped.empty()) out += "# " + pre + "*: projected: " + dropped + "\n";
  if (!slot.note.empty()) out += "# " + pre + "ID: " + slot.note + "\n";
  if (slot.device_id) out += "1\t1\t" + pre + "ID\t" + detail::id_text(*slot.device_id) + "\t6\n";
  const char* ax[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i) out += "1\t1\t" + pre + ax[i] + "OFF\t" + detail::num((*off)(i)) + "\t9\n";
  return out;
}

// TC_A*, TC_G*, TC_B* (PX4's TemperatureCompensation: offset = Σ Xk·(T − TREF)^k, T clamped
// to [TMIN, TMAX], subtracted from the raw reading; the slot follows the device id).
std::string thermal_lines(const InputResult& r) {
  std::string out;
  std::set<std::string> enabled;
  auto line = [&](const std::string& n, const std::string& v, int type) { out += "1\t1\t" + n + "\t" + v + "\t" + std::to_string(type) + "\n"; };
  for (const ThermalResult& t : r.thermal) {
    const char* k = t.sensor == ThermalSensor::kAccel ? "A" : t.sensor == ThermalSensor::kGyro ? "G" : "B";
    const std::string pre = fmt::format("TC_{}{}_", k, t.instance);
    if (t.instance < 0 || t.instance > 3) {
      out += "# " + pre + "*: PX4 has thermal slots 0..3 only; not written\n";
      continue;
    }
    if (enabled.insert(k).second) line(fmt::format("TC_{}_ENABLE", k), "1", 6);
    if (t.device_id) line(pre + "ID", detail::id_text(t.device_id), 6);
    else out += "# " + pre + "ID: the log gives no device id; set it to the sensor's CAL_*_ID or PX4 will not apply " + pre + "*\n";
    line(pre + "TREF", detail::num(t.poly.tref_degc), 9);
    line(pre + "TMIN", detail::num(t.poly.tmin_degc), 9);
    line(pre + "TMAX", detail::num(t.poly.tmax_degc), 9);
    if (t.sensor == ThermalSensor::kBaro) {
      for (int p = 0; p <= 5; ++p) line(pre + "X" + std::to_string(p), detail::num(p <= t.poly.order() ? t.poly.coeff(0, p) : 0), 9);
      continue;
    }
    for (int p = 0; p <= 3; ++p)
      for (int a = 0; a < 3; ++a) line(fmt::format("{}X{}_{}", pre, p, a), detail::num(p <= t.poly.order() ? t.poly.coeff(a, p) : 0), 9);
    if (t.sensor == ThermalSensor::kGyro) {
      // X0 holds the whole bias (as process_sensor_caldata.py writes it): the static offset goes.
      out += fmt::format("# TC_G{0}_X0_*: the whole gyro bias at TREF; CAL_GYRO{0}_*OFF are set to 0 so it is not removed twice\n",
                         t.instance);
      for (const char* ax : {"X", "Y", "Z"}) line(fmt::format("CAL_GYRO{}_{}OFF", t.instance, ax), "0", 9);
    }
  }
  return out;
}

// CAL_MAGn_{X,Y,Z}COMP from a flight fit's interference. PX4 adds p·c to the raw reading
// before offsets and scale, m = S·(raw + p·c − off), p the throttle 0..1 (CAL_MAG_COMP_TYP 1,
// c in G) or battery 0's current in kA (2, c in G/kA); the fit adds k·u after M = S, so
// c = S⁻¹·k·(u/p): S⁻¹·k for throttle, 1000·S⁻¹·k for current. COMP_TYP is one for all.
std::string comp_lines(const SensorResult& s, const Mat3& S, const std::string& pre, std::string* comp_typ) {
  if (!s.flight || s.flight->interference_source.empty()) return {};
  if (!detail::interference_to_export(s)) return "# " + pre + "*COMP: the flight did not determine the interference; not written\n";
  const bool thr = s.flight->interference_source == "throttle";
  const std::string type = thr ? "1" : "2";
  std::string out;
  if (!comp_typ->empty() && *comp_typ != type)
    out += "# " + pre + "*COMP: fitted per " + s.flight->interference_source + ", but CAL_MAG_COMP_TYP is already " + *comp_typ + "\n";
  if (comp_typ->empty()) *comp_typ = type;
  const Vec3 c = S.inverse() * s.flight->per_unit * (thr ? 1.0 : 1000.0);
  const char* ax[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i) out += "1\t1\t" + pre + ax[i] + "COMP\t" + detail::num(c(i)) + "\t9\n";
  return out;
}

class Px4Exporter final : public Exporter {
 public:
  std::string name() const override { return "px4"; }
  std::string file_extension() const override { return ".params"; }
  Expected<std::string> render(const InputResult& r, const ExportOptions& o) const override {
    std::string out = "# Onboard parameters for Vehicle 1\n#\n# Written by imucal " + r.imucal_version + " from " + r.input +
                      "\n# PX4 convention: offsets subtracted, sensor frame, gauss.\n#\n"
                      "# Vehicle-Id Component-Id Name Value Type\n";
    int written = 0;
    std::set<std::string> slots;
    std::string comp_typ;  // "1" throttle, "2" current: set by the first compass with interference
    for (const SensorResult& s : r.calibrations) {
      if (s.calibration.sensor.kind == SensorKind::kGyro) {
        auto g = gyro_lines(s, o, &slots);
        if (!g) return g.error();
        out += *g;
        ++written;
        continue;
      }
      auto p = detail::firmware_form(s, o, "PX4");
      if (!p) return p.error();
      const detail::SlotChoice slot = detail::export_slot(s, Firmware::kPx4);
      if (slot.slot < 0 || slot.slot > 3) return make_error(ErrorCode::kUnsupported, "PX4 has calibration slots 0..3 only");
      const bool acc = s.calibration.sensor.kind == SensorKind::kAccel;
      const std::string pre = std::string(acc ? "CAL_ACC" : "CAL_MAG") + std::to_string(slot.slot) + "_";
      if (!slots.insert(pre).second)
        return make_error(ErrorCode::kUnsupported, "two calibrations for the same PX4 slot " + pre + "*: export them one at a time");
      if (!p->exact) out += "# " + pre + "*: projected: " + p->what + "\n";
      if (!slot.note.empty()) out += "# " + pre + "ID: " + slot.note + "\n";
      auto line = [&](const std::string& n, double v) { out += "1\t1\t" + pre + n + "\t" + detail::num(v) + "\t9\n"; };
      // The slot applies to the sensor whose device id it holds (INT32, type 6).
      if (slot.device_id) out += "1\t1\t" + pre + "ID\t" + detail::id_text(*slot.device_id) + "\t6\n";
      const Affine& a = p->affine;
      const char* ax[3] = {"X", "Y", "Z"};
      for (int i = 0; i < 3; ++i) line(std::string(ax[i]) + "OFF", -a.b(i));  // OFF is subtracted
      for (int i = 0; i < 3; ++i) line(std::string(ax[i]) + "SCALE", a.M(i, i));
      if (!acc) {
        line("XODIAG", a.M(0, 1));
        line("YODIAG", a.M(0, 2));
        line("ZODIAG", a.M(1, 2));
        out += comp_lines(s, a.M, pre, &comp_typ);
      }
      ++written;
    }
    if (!comp_typ.empty()) out += "1\t1\tCAL_MAG_COMP_TYP\t" + comp_typ + "\t6\n";
    if (!r.thermal.empty()) {
      out += thermal_lines(r);
      ++written;
    }
    if (written == 0)
      return make_error(ErrorCode::kInsufficientData, "no accelerometer, magnetometer, gyroscope or thermal calibration to export");
    return out;
  }
};

}  // namespace

void register_px4_params(Registry& registry) { registry.add_exporter(std::make_unique<Px4Exporter>()); }

}  // namespace imucal

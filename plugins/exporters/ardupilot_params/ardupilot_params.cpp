#include "plugins/exporters/ardupilot_params/ardupilot_params.hpp"

#include <cmath>
#include <fmt/format.h>
#include <memory>

#include "imucal/input_result.hpp"
#include "imucal/registry.hpp"
#include "plugins/exporters/param_common.hpp"

namespace imucal {
namespace {

// INS_GYROFFS_* / INS_GYRnOFFS_* (rad/s, subtracted) and INS_GYRn_ID.
Expected<std::string> gyro_lines(const SensorResult& s, const ExportOptions& o, std::set<std::string>* slots) {
  std::string dropped;
  auto off = detail::gyro_offsets(s, o, "ArduPilot", &dropped);
  if (!off) return off.error();
  const detail::SlotChoice slot = detail::export_slot(s, Firmware::kArduPilot);
  if (slot.slot < 0 || slot.slot > 2) return make_error(ErrorCode::kUnsupported, "ArduPilot parameters cover instances 0..2 only");
  const std::string id_name = device_id_param(Firmware::kArduPilot, SensorKind::kGyro, slot.slot);
  if (!slots->insert(id_name).second)
    return make_error(ErrorCode::kUnsupported, "two calibrations for the same ArduPilot slot (" + id_name + "): export them one at a time");
  const std::string pre = slot.slot == 0 ? "INS_GYROFFS_" : "INS_GYR" + std::to_string(slot.slot + 1) + "OFFS_";
  std::string out;
  if (!dropped.empty()) out += "# " + pre + "*: projected: " + dropped + "\n";
  if (!slot.note.empty()) out += "# " + id_name + ": " + slot.note + "\n";
  if (slot.device_id) out += id_name + "," + detail::id_text(*slot.device_id) + "\n";
  const char* ax[3] = {"X", "Y", "Z"};
  for (int i = 0; i < 3; ++i) out += pre + ax[i] + "," + detail::num((*off)(i)) + "\n";
  return out;
}

// COMPASS_MOTn_* and COMPASS_MOTCT from a flight fit's interference: the firmware adds
// MOT·u to the corrected field (mGauss; u the current in A for MOTCT 2, the throttle 0..1 for
// MOTCT 1), as the fit adds k·u after M, so MOT = 1000·k. MOTCT is one for all compasses.
std::string motor_lines(const SensorResult& s, const std::string& n, std::string* motct) {
  if (!s.flight || s.flight->interference_source.empty()) return {};
  if (!detail::interference_to_export(s)) return "# COMPASS_MOT" + n + "_*: the flight did not determine the interference; not written\n";
  const std::string& src = s.flight->interference_source;
  const std::string type = src == "throttle" ? "1" : "2";
  std::string out;
  if (!motct->empty() && *motct != type) out += "# COMPASS_MOT" + n + "_*: fitted per " + src + ", but COMPASS_MOTCT is already " + *motct + "\n";
  if (motct->empty()) *motct = type;
  const char* ax[3] = {"X", "Y", "Z"};
  const Vec3 k = s.calibration.frame.identity() ? s.flight->per_unit : Vec3(s.calibration.frame.body_from_raw * s.flight->per_unit);
  for (int i = 0; i < 3; ++i) out += "COMPASS_MOT" + n + "_" + ax[i] + "," + detail::num(1000 * k(i)) + "\n";
  return out;
}

// p(T) about a new reference: the same polynomial, its coefficients by the binomial shift.
Eigen::MatrixXd recentred(const ThermalPolynomial& p, double new_tref) {
  const double d = new_tref - p.tref_degc;
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(p.coeff.rows(), p.coeff.cols());
  for (int k = 0; k < p.coeff.cols(); ++k)
    for (int j = 0; j <= k; ++j) {
      double binom = 1;
      for (int i = 0; i < j; ++i) binom = binom * (k - i) / (i + 1);
      c.col(k - j) += p.coeff.col(k) * binom * std::pow(d, j);
    }
  return c;
}

// INS_TCALn_* (AP_InertialSensor_tempcal: the firmware subtracts p(T − tmid) − p(CALTEMP − tmid),
// tmid the middle of [TMIN, TMAX], p without its constant, stored × 1e6). Accel and gyro of one
// IMU share TMIN/TMAX: the gyro's polynomial is moved to the accelerometer's range.
std::string thermal_lines(const InputResult& r) {
  std::string out;
  auto line = [&](const std::string& name, double v) { out += name + "," + detail::num(v) + "\n"; };
  for (int imu = 0; imu < 3; ++imu) {
    const ThermalResult *acc = nullptr, *gyr = nullptr;
    for (const ThermalResult& t : r.thermal) {
      if (t.instance != imu) continue;
      if (t.sensor == ThermalSensor::kAccel) acc = &t;
      if (t.sensor == ThermalSensor::kGyro) gyr = &t;
    }
    if (!acc && !gyr) continue;
    const ThermalPolynomial& range = acc ? acc->poly : gyr->poly;
    const std::string pre = fmt::format("INS_TCAL{}_", imu + 1);
    line(pre + "ENABLE", 1);
    line(pre + "TMIN", range.tmin_degc);
    line(pre + "TMAX", range.tmax_degc);
    const double tmid = 0.5 * (range.tmin_degc + range.tmax_degc);
    for (const auto& [t, name] : {std::pair{acc, "ACC"}, std::pair{gyr, "GYR"}}) {
      const Eigen::MatrixXd c = t ? recentred(t->poly, tmid) : Eigen::MatrixXd::Zero(3, 4);
      if (t && t != acc && acc && (t->poly.tmin_degc != range.tmin_degc || t->poly.tmax_degc != range.tmax_degc))
        out += fmt::format("# {}GYR*: moved to the accelerometer's range {:.2f}..{:.2f} degC\n", pre, range.tmin_degc, range.tmax_degc);
      for (int k = 1; k <= 3; ++k)
        for (int a = 0; a < 3; ++a) line(fmt::format("{}{}{}_{}", pre, name, k, "XYZ"[a]), k < c.cols() ? 1e6 * c(a, k) : 0.0);
    }
  }
  for (const ThermalResult& t : r.thermal)
    if (t.sensor == ThermalSensor::kBaro) out += fmt::format("# baro{}: ArduPilot stores no barometer thermal polynomial; not written\n", t.instance);
  return out;
}

// ArduPilot calibrates three compasses (COMPASS_OFS..OFS3); COMPASS_DEV_ID4..8 only list
// further detected devices, which the firmware does not use: a fourth is said, not written.
std::string fourth_compass_note(const SensorResult& s, const detail::SlotChoice& slot) {
  return fmt::format("# mag{}{}: not exported: ArduPilot calibrates three compasses (COMPASS_OFS..OFS3_*); a fourth is only "
                     "listed as a detected device (COMPASS_DEV_ID4..8) and not used\n",
                     s.calibration.sensor.instance, slot.device_id ? fmt::format(" (device id {})", *slot.device_id) : "");
}

class ArduPilotExporter final : public Exporter {
 public:
  std::string name() const override { return "ardupilot"; }
  std::string file_extension() const override { return ".param"; }
  Expected<std::string> render(const InputResult& r, const ExportOptions& o) const override {
    std::string out = "# Written by imucal " + r.imucal_version + " from " + r.input +
                      "\n# ArduPilot convention: accel offsets subtracted; compass offsets added, mGauss.\n";
    int written = 0;
    std::set<std::string> slots;
    std::string motct;  // "1" throttle, "2" current: set by the first compass with interference
    for (const SensorResult& s : r.calibrations) {
      if (s.calibration.sensor.kind == SensorKind::kGyro) {
        auto g = gyro_lines(s, o, &slots);
        if (!g) return g.error();
        out += *g;
        ++written;
        continue;
      }
      const detail::SlotChoice slot = detail::export_slot(s, Firmware::kArduPilot);
      const int inst = slot.slot;
      if (inst > 2 && s.calibration.sensor.kind == SensorKind::kMag) {
        out += fourth_compass_note(s, slot);
        continue;
      }
      if (inst < 0 || inst > 2) return make_error(ErrorCode::kUnsupported, "ArduPilot parameters cover instances 0..2 only");
      auto p = detail::firmware_form(s, o, "ArduPilot");
      if (!p) return p.error();
      const bool acc = s.calibration.sensor.kind == SensorKind::kAccel;
      const std::string id_name = device_id_param(Firmware::kArduPilot, s.calibration.sensor.kind, inst);
      if (!slots.insert(id_name).second)
        return make_error(ErrorCode::kUnsupported, "two calibrations for the same ArduPilot slot (" + id_name + "): export them one at a time");
      const std::string n = inst == 0 ? "" : std::to_string(inst + 1);
      Affine a = p->affine;
      const char* ax[3] = {"X", "Y", "Z"};
      auto line = [&](const std::string& name, double v) { out += name + "," + detail::num(v) + "\n"; };
      // ArduPilot turns the compass into the body frame first and corrects there: body =
      // D·(R·raw + OFS) = (R·M·Rᵀ)·(R·raw + R·b) for the fit's M, b in the compass's axes.
      if (const SensorFrame& f = s.calibration.frame; !acc && !f.identity()) {
        const Mat3& R = f.body_from_raw;
        a.M = R * a.M * R.transpose();
        a.b = R * a.b;
        out += "# COMPASS_*" + n + ": in the body frame, the compass turned by " + f.source + "\n";
      }
      if (!p->exact) out += "# projected: " + p->what + "\n";
      if (!slot.note.empty()) out += "# " + id_name + ": " + slot.note + "\n";
      // The slot applies to the sensor whose device id it holds.
      if (slot.device_id) out += id_name + "," + detail::id_text(*slot.device_id) + "\n";
      if (acc) {
        for (int i = 0; i < 3; ++i) line("INS_ACC" + n + "OFFS_" + ax[i], -a.b(i));
        for (int i = 0; i < 3; ++i) line("INS_ACC" + n + "SCAL_" + ax[i], a.M(i, i));
      } else {
        // m_mG = M·(raw_mG + 1000·b); take the scalar part out into COMPASS_SCALE when it fits.
        double sc = std::cbrt(a.M.determinant());
        if (!(sc >= 1 / 1.5 && sc <= 1.5)) sc = 1;
        const Mat3 D = a.M / sc;
        for (int i = 0; i < 3; ++i) line("COMPASS_OFS" + n + "_" + ax[i], 1000 * a.b(i));
        for (int i = 0; i < 3; ++i) line("COMPASS_DIA" + n + "_" + ax[i], D(i, i));
        line("COMPASS_ODI" + n + "_X", D(0, 1));
        line("COMPASS_ODI" + n + "_Y", D(0, 2));
        line("COMPASS_ODI" + n + "_Z", D(1, 2));
        line(inst == 0 ? "COMPASS_SCALE" : "COMPASS_SCALE" + n, sc);
        out += motor_lines(s, n, &motct);
      }
      ++written;
    }
    if (!motct.empty()) out += "COMPASS_MOTCT," + motct + "\n";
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

void register_ardupilot_params(Registry& registry) { registry.add_exporter(std::make_unique<ArduPilotExporter>()); }

}  // namespace imucal

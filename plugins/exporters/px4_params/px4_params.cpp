#include "plugins/exporters/px4_params/px4_params.hpp"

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
      }
      ++written;
    }
    if (written == 0) return make_error(ErrorCode::kInsufficientData, "no accelerometer, magnetometer or gyroscope calibration to export");
    return out;
  }
};

}  // namespace

void register_px4_params(Registry& registry) { registry.add_exporter(std::make_unique<Px4Exporter>()); }

}  // namespace imucal

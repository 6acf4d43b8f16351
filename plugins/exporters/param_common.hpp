#pragma once
// Shared by the firmware exporters: which calibrations can go to a firmware, and in what units.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "imucal/calibrate.hpp"
#include "imucal/projection.hpp"

namespace imucal::detail {

/// Where a calibration goes in `firmware`'s parameters: the slot matched by device id when
/// the log said, else the sensor's instance; the id itself only in that firmware's numbering
/// (PX4 and ArduPilot number device types differently).
struct SlotChoice {
  int slot = 0;
  std::optional<std::uint32_t> device_id;
  std::string note;  ///< a comment line for the file when the id cannot be written
};

inline SlotChoice export_slot(const SensorResult& s, Firmware firmware) {
  SlotChoice c;
  c.slot = s.calibration.sensor.instance;
  if (!s.device) return c;
  if (s.device->firmware != firmware) {
    c.note = std::string(to_string(s.calibration.sensor.kind)) + std::to_string(s.calibration.sensor.instance) +
             ": device id " + std::to_string(s.device->device_id) + " is in " + std::string(to_string(s.device->firmware)) +
             "'s numbering, not written; set the slot's id on the vehicle";
    return c;
  }
  if (s.device->slot >= 0) c.slot = s.device->slot;
  if (s.device->device_id != 0) c.device_id = s.device->device_id;
  return c;
}

/// A device id as the int32 parameter both firmwares store it in.
inline std::string id_text(std::uint32_t id) { return std::to_string(static_cast<std::int32_t>(id)); }

inline std::string num(double v) { return fmt::format("{:.9g}", v); }

/// The affine map a firmware should apply to raw SI readings, with calibrated output in SI
/// (m/s², gauss), or why it cannot.
inline Expected<Projection> firmware_form(const SensorResult& s, const ExportOptions& o, const std::string& firmware) {
  const Calibration& c = s.calibration;
  const std::string who = std::string(to_string(c.sensor.kind)) + std::to_string(c.sensor.instance);
  if (c.raw_unit_kind() != Unit::kMps2 && c.raw_unit_kind() != Unit::kGauss) {
    return make_error(ErrorCode::kUnsupported, who + ": raw data in " + c.raw_unit + " cannot become " + firmware +
                                                   " parameters (they act on m/s^2 / gauss)");
  }
  Affine a = c.affine;
  if (c.sensor.kind == SensorKind::kAccel) {
    if (std::abs(s.target.value - 9.8) > 0.5) {
      return make_error(ErrorCode::kUnsupported, who + ": fitted to |a| = " + num(s.target.value) +
                                                     ", not gravity in m/s^2; refit with the default --gravity to export");
    }
    Projection p = project_diagonal(a);
    if (!p.exact && !o.allow_projection) {
      return make_error(ErrorCode::kUnsupported, who + ": " + firmware + " stores only per-axis accelerometer scales; this " +
                                                     c.model + " result has " + p.what + ". Use --project to accept that");
    }
    return p;
  }
  if (c.normalized) a.M *= c.normalization;  // calibrated magnitude = the raw field, in gauss
  Projection p = project_symmetric(a);
  if (!p.exact && !o.allow_projection) {
    return make_error(ErrorCode::kUnsupported, who + ": " + firmware + " stores a symmetric soft-iron matrix; this " + c.model +
                                                   " result is not symmetric (" + p.what + "). Use --project to accept that");
  }
  return p;
}

/// A flight fit's interference worth writing: fitted, and at least one axis determined by the
/// flight (all held at 0 would overwrite the vehicle's own compensation with nothing).
inline bool interference_to_export(const SensorResult& s) {
  if (!s.flight || s.flight->interference_source.empty()) return false;
  const std::vector<std::string>& d = s.flight->determined;
  for (const char* k : {"k_x", "k_y", "k_z"})
    if (std::find(d.begin(), d.end(), k) != d.end()) return true;
  return false;
}

/// A gyroscope's offsets as the firmwares store them (rad/s, subtracted: corrected = raw − off),
/// or why it cannot: both firmwares store no gyro scale or misalignment, so a result with them
/// needs --project, which keeps the offsets and says what was dropped in `dropped`.
inline Expected<Vec3> gyro_offsets(const SensorResult& s, const ExportOptions& o, const std::string& firmware, std::string* dropped) {
  const Calibration& c = s.calibration;
  const std::string who = "gyro" + std::to_string(c.sensor.instance);
  if (c.raw_unit != "rad/s")
    return make_error(ErrorCode::kUnsupported, who + ": raw data in " + c.raw_unit + " cannot become " + firmware +
                                                   " parameters (they act on rad/s)");
  const double off_identity = (c.affine.M - Mat3::Identity()).cwiseAbs().maxCoeff();
  if (off_identity > 1e-6) {
    const std::string what = "scale and misalignment (largest |M - I| = " + num(off_identity) + ")";
    if (!o.allow_projection)
      return make_error(ErrorCode::kUnsupported, who + ": " + firmware + " stores only gyro offsets; this " + c.model +
                                                     " result has " + what + ". Use --project to write the offsets alone");
    *dropped = what + " dropped";
  }
  return Vec3(-c.affine.b);
}

}  // namespace imucal::detail

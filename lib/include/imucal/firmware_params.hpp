#pragma once
/// @file firmware_params.hpp
/// Parameter files as ground stations save them, and undoing the autopilot's calibration.

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// Parameter name → value (firmware names, firmware units).
using ParamSet = std::map<std::string, double>;

/// Parses a parameter file: QGroundControl's tab-separated `.params`
/// (`vehicle component NAME VALUE TYPE`), or `NAME VALUE` / `NAME,VALUE` lines
/// (Mission Planner, MAVProxy). `#` starts a comment. `origin` names the file in errors.
IMUCAL_EXPORT Expected<ParamSet> parse_param_text(std::string_view text, std::string_view origin);
/// Reads and parses a parameter file.
IMUCAL_EXPORT Expected<ParamSet> load_param_file(const std::string& path);

enum class Firmware { kPx4, kArduPilot };
IMUCAL_EXPORT std::string_view to_string(Firmware fw);

/// The autopilot's own calibration of one sensor, as an affine map from the driver's raw
/// reading (imucal units: m/s², gauss) to what it logs or streams.
struct FirmwareCalibration {
  Firmware firmware = Firmware::kPx4;
  SensorId sensor;
  Affine forward;                    ///< logged = forward.M · (raw + forward.b)
  std::vector<std::string> used;     ///< parameters read
  std::vector<std::string> warnings; ///< terms that could not be undone (thermal, motor comp)
  /// raw = M⁻¹ · logged − b (the course's step 2).
  Vec3 to_raw(const Vec3& logged) const { return forward.invert(logged); }
};

/// Builds the firmware calibration of `sensor` (accel or mag) from parameters, with the
/// formulas of PX4 (`CAL_ACCn_*`, `CAL_MAGn_*`, `SENS_BOARD_*`) or ArduPilot
/// (`INS_ACCOFFS*`, `INS_ACCSCAL*`, `COMPASS_OFS*`, `COMPASS_DIA*`, `COMPASS_ODI*`,
/// `COMPASS_SCALE*`, `AHRS_ORIENTATION`, `COMPASS_ORIENT*`). The firmware is detected from
/// the names. Errors when no calibration for that instance is present or a rotation is unknown.
IMUCAL_EXPORT Expected<FirmwareCalibration> firmware_calibration(const ParamSet& params,
                                                                 SensorId sensor);

/// Rotation matrix of a PX4/ArduPilot/MAVLink sensor-rotation enum value (0..40).
IMUCAL_EXPORT Expected<Mat3> rotation_from_enum(int value);

}  // namespace imucal

#pragma once
/// @file firmware_params.hpp
/// Parameter files as ground stations save them, and undoing the autopilot's calibration.

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/calibration.hpp"
#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/types.hpp"

namespace imucal {

/// Parameter name → value (firmware names, firmware units).
using ParamSet = std::map<std::string, double>;

/// One parameter line of a file.
struct ParamEntry {
  std::string name;
  double value = 0;
  std::size_t line = 0;  ///< 1-based line in the file
  int vehicle = -1;      ///< QGroundControl's vehicle (system) id; -1 when the layout has none
  int component = -1;    ///< QGroundControl's component id; -1 when none
  int type = -1;         ///< QGroundControl's MAV_PARAM_TYPE (1..8 whole numbers, 9, 10 real); -1 when none
};

/// A parameter file as written, line by line.
struct ParamFile {
  std::string origin;               ///< the file, as named in messages
  std::vector<ParamEntry> entries;  ///< in file order
  std::vector<int> vehicles;        ///< vehicle ids it names, in order of first appearance
};

/// Parses a parameter file: QGroundControl's tab-separated `.params`
/// (`vehicle component NAME VALUE TYPE`), or `NAME VALUE` / `NAME,VALUE` lines
/// (Mission Planner, MAVProxy). `#` starts a comment; a UTF-8 byte order mark is ignored.
/// Refused, with `origin:line` and the reason: a value that is not a finite number, a decimal
/// comma (`0,1`), a whole-number type (QGC type 1..8) holding a fraction, extra fields.
IMUCAL_EXPORT Expected<ParamFile> parse_param_file(std::string_view text, std::string_view origin);
/// parse_param_file() as name → value (a name given twice: the last line's value).
IMUCAL_EXPORT Expected<ParamSet> parse_param_text(std::string_view text, std::string_view origin);
/// Reads and parses a parameter file.
IMUCAL_EXPORT Expected<ParamSet> load_param_file(const std::string& path);

enum class Firmware { kPx4, kArduPilot };
/// "px4", "ardupilot" (the names in JSON, logs' firmware info and exporter names).
IMUCAL_EXPORT std::string_view to_string(Firmware fw);
/// Inverse of to_string(Firmware); std::nullopt for any other name ("" = unknown).
IMUCAL_EXPORT std::optional<Firmware> firmware_from_string(std::string_view name);
/// "PX4", "ArduPilot": the firmware's own spelling, for messages.
IMUCAL_EXPORT std::string_view display_name(Firmware fw);

/// A parameter file checked for undoing an autopilot's calibration (`--decal-params`).
struct DecalParams {
  std::string origin;                        ///< the file
  int vehicle = -1;                          ///< the vehicle its values are of; -1: the file names none
  std::vector<Firmware> firmwares;           ///< whose calibration parameters it holds (by their names)
  ParamSet params;                           ///< that vehicle's parameters
  std::map<std::string, std::size_t> lines;  ///< the line each value came from
  std::vector<std::string> warnings;         ///< names repeated with the same value
};

/// Checks `file` for use by firmware_calibration(): one vehicle (`sysid`, or the only one the
/// file names; -1 = not chosen), every name once (a repeat with the same value is a warning,
/// with another value an error), and the calibration parameters imucal reads in range
/// (offsets, scales, off-diagonals, board angles) and whole where the firmware stores
/// integers (rotation codes, flags, device ids). Errors name `file:line` and the reason.
IMUCAL_EXPORT Expected<DecalParams> check_decal_params(const ParamFile& file, int sysid = -1);
/// Reads, parses and checks a parameter file (load_param_file(), then check_decal_params()).
IMUCAL_EXPORT Expected<DecalParams> load_decal_params(const std::string& path, int sysid = -1);

/// The autopilot's own calibration of one sensor, as an affine map from the driver's raw
/// reading (imucal units: m/s², gauss) to what it logs or streams.
struct FirmwareCalibration {
  Firmware firmware = Firmware::kPx4;
  SensorId sensor;
  Affine forward;                    ///< logged = forward.M · (raw + forward.b)
  std::string rotation_source;       ///< the parameters of the rotation in forward.M ("PX4 CAL_MAG0_ROT = 4 (ROTATION_YAW_180)")
  std::vector<std::string> used;     ///< parameters read
  std::vector<std::string> warnings; ///< terms that could not be undone (thermal, motor comp)
  /// The firmware's motor/power compensation, u·c with u the battery current (A) or the throttle
  /// (0..1): "current", "throttle" or "" (off). ArduPilot adds it to the corrected field
  /// (COMPASS_MOT), PX4 to the raw reading before offsets and scale (CAL_MAGn_*COMP); in gauss
  /// per unit of u, so that logged = forward.M · (raw + u·comp_raw + forward.b) + u·comp_logged.
  std::string comp_source;
  Vec3 comp_logged_per_unit = Vec3::Zero();
  Vec3 comp_raw_per_unit = Vec3::Zero();
  /// raw = M⁻¹ · logged − b (the course's step 2).
  Vec3 to_raw(const Vec3& logged) const { return forward.invert(logged); }
  /// The same with the compensation at u undone.
  Vec3 to_raw(const Vec3& logged, double u) const { return forward.invert(logged - u * comp_logged_per_unit) - u * comp_raw_per_unit; }
};

/// Builds the firmware calibration of `sensor` (accel or mag) from parameters, with the
/// formulas of PX4 (`CAL_ACCn_*`, `CAL_MAGn_*`, `SENS_BOARD_*`) or ArduPilot
/// (`INS_ACCOFFS*`, `INS_ACCSCAL*`, `COMPASS_OFS*`, `COMPASS_DIA*`, `COMPASS_ODI*`,
/// `COMPASS_SCALE*`, `AHRS_ORIENTATION`, `COMPASS_ORIENT*`). The firmware is detected from
/// the names. Errors when no calibration for that instance is present or a rotation is unknown.
IMUCAL_EXPORT Expected<FirmwareCalibration> firmware_calibration(const ParamSet& params,
                                                                 SensorId sensor);

/// PX4's rotation of a sensor slot into the body frame (`sensor.instance` the slot): the board
/// offsets SENS_BOARD_{X,Y,Z}_OFF times Rot(CAL_MAGn_ROT) (CAL_ACCn_ROT, ...), or Rot(SENS_BOARD_ROT)
/// when that is -1 or absent (an internal sensor), with the parameters named. Errors for an
/// unknown rotation code.
IMUCAL_EXPORT Expected<SensorFrame> px4_sensor_frame(const ParamSet& params, SensorId sensor);

/// Rotation matrix of a PX4/ArduPilot/MAVLink sensor-rotation enum value (0..40).
IMUCAL_EXPORT Expected<Mat3> rotation_from_enum(int value);

}  // namespace imucal

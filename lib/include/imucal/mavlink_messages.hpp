#pragma once
/// @file mavlink_messages.hpp
/// The messages imucal sends (payload builders, in the wire order MAVLink's common.xml gives:
/// fields sorted by size, extensions last) and a
/// sender that frames them with its own sequence counter.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/mavlink.hpp"

namespace imucal::mavlink {

/// MAV_PARAM_TYPE values.
enum class ParamType : std::uint8_t {
  kUint8 = 1, kInt8 = 2, kUint16 = 3, kInt16 = 4, kUint32 = 5, kInt32 = 6, kReal32 = 9,
};

/// How a vehicle packs integer parameters into PARAM_VALUE/PARAM_SET's float field.
enum class ParamEncoding {
  kBytewise,  ///< PX4: the int32's bytes are copied into the float (memcpy)
  kCCast,     ///< ArduPilot: the value converted to float
};

/// A parameter value exactly as it travels: 4 payload bytes and the type (never carried
/// through float arithmetic, so bytewise int32 patterns that are signalling NaNs survive).
struct ParamWire {
  std::uint8_t bytes[4] = {0, 0, 0, 0};
  ParamType type = ParamType::kReal32;
};
/// The value a ParamWire stands for.
IMUCAL_EXPORT double decode_param(const ParamWire& w, ParamEncoding enc);
/// The wire form of `value` for a parameter of `type`.
IMUCAL_EXPORT ParamWire encode_param(double value, ParamType type, ParamEncoding enc);

/// A decoded PARAM_VALUE.
struct ParamValue {
  std::string id;            ///< up to 16 characters
  ParamWire wire;
  std::uint16_t count = 0;   ///< param_count
  std::uint16_t index = 0;   ///< param_index (65535 = "not from the list")
};
IMUCAL_EXPORT ParamValue decode_param_value(const std::vector<std::uint8_t>& payload);

/// HEARTBEAT (0): MAV_TYPE, MAV_AUTOPILOT, MAV_MODE_FLAG, custom mode, MAV_STATE; mavlink_version 3.
IMUCAL_EXPORT std::vector<std::uint8_t> heartbeat_payload(std::uint8_t type, std::uint8_t autopilot,
                                                          std::uint8_t base_mode, std::uint32_t custom_mode,
                                                          std::uint8_t system_status);
/// COMMAND_LONG (76): MAV_CMD `command` with param1..7 (units per command; 511: message id, interval µs).
IMUCAL_EXPORT std::vector<std::uint8_t> command_long_payload(std::uint8_t target_sys, std::uint8_t target_comp,
                                                             std::uint16_t command, const float (&params)[7],
                                                             std::uint8_t confirmation = 0);
/// PARAM_REQUEST_LIST (21): the vehicle answers with every PARAM_VALUE.
IMUCAL_EXPORT std::vector<std::uint8_t> param_request_list_payload(std::uint8_t target_sys, std::uint8_t target_comp);
/// By name (index −1) when `name` is not empty, else by index.
IMUCAL_EXPORT std::vector<std::uint8_t> param_request_read_payload(std::uint8_t target_sys, std::uint8_t target_comp,
                                                                   std::string_view name, std::int16_t index);
/// PARAM_SET (23): `value` already in the vehicle's encoding and type (encode_param).
IMUCAL_EXPORT std::vector<std::uint8_t> param_set_payload(std::uint8_t target_sys, std::uint8_t target_comp,
                                                          std::string_view name, const ParamWire& value);
/// REQUEST_DATA_STREAM (66, ArduPilot): MAV_DATA_STREAM group at `rate_hz`, start or stop.
IMUCAL_EXPORT std::vector<std::uint8_t> request_data_stream_payload(std::uint8_t target_sys, std::uint8_t target_comp,
                                                                    std::uint8_t stream_id, std::uint16_t rate_hz,
                                                                    bool start);

/// Frames messages from one system/component with a running sequence number.
class IMUCAL_EXPORT Sender {
 public:
  Sender(std::uint8_t sysid, std::uint8_t compid) : sysid_(sysid), compid_(compid) {}
  /// MAVLink version to send (2 once the vehicle has sent v2, docs/live.md step 2).
  void set_version(std::uint8_t v) { version_ = v; }
  std::uint8_t version() const { return version_; }
  /// The framed message (v1 or v2 per set_version; v2 payloads trimmed), sequence incremented.
  std::vector<std::uint8_t> frame(std::uint32_t msgid, const std::vector<std::uint8_t>& payload);

 private:
  std::uint8_t sysid_, compid_, seq_ = 0, version_ = 1;
};

/// MAV_CMD ids imucal uses.
inline constexpr std::uint16_t kCmdSetMessageInterval = 511;
inline constexpr std::uint16_t kCmdRequestMessage = 512;

}  // namespace imucal::mavlink

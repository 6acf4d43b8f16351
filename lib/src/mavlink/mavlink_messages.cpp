#include "imucal/mavlink_messages.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace imucal::mavlink {
namespace {

template <class T>
void put(std::vector<std::uint8_t>& p, std::size_t off, T v) {
  std::memcpy(p.data() + off, &v, sizeof(T));
}
void put_name(std::vector<std::uint8_t>& p, std::size_t off, std::string_view name) {
  // char[16]: NUL-terminated when shorter, not when exactly 16 (common.xml, PARAM_VALUE.param_id).
  std::memcpy(p.data() + off, name.data(), std::min<std::size_t>(name.size(), 16));
}

}  // namespace

double decode_param(const ParamWire& w, ParamEncoding enc) {
  float f;
  std::memcpy(&f, w.bytes, 4);
  if (w.type == ParamType::kReal32 || enc == ParamEncoding::kCCast) return static_cast<double>(f);
  switch (w.type) {
    case ParamType::kUint8: return w.bytes[0];
    case ParamType::kInt8: return static_cast<std::int8_t>(w.bytes[0]);
    case ParamType::kUint16: { std::uint16_t v; std::memcpy(&v, w.bytes, 2); return v; }
    case ParamType::kInt16: { std::int16_t v; std::memcpy(&v, w.bytes, 2); return v; }
    case ParamType::kUint32: { std::uint32_t v; std::memcpy(&v, w.bytes, 4); return v; }
    case ParamType::kInt32: { std::int32_t v; std::memcpy(&v, w.bytes, 4); return v; }
    default: return static_cast<double>(f);
  }
}

ParamWire encode_param(double value, ParamType type, ParamEncoding enc) {
  ParamWire w;
  w.type = type;
  if (type == ParamType::kReal32 || enc == ParamEncoding::kCCast) {
    float f = static_cast<float>(type == ParamType::kReal32 ? value : std::round(value));
    std::memcpy(w.bytes, &f, 4);
    return w;
  }
  const double r = std::isfinite(value) ? std::round(value) : 0.0;  // clamp passes NaN through
  switch (type) {
    case ParamType::kUint8: w.bytes[0] = static_cast<std::uint8_t>(std::clamp(r, 0.0, 255.0)); break;
    case ParamType::kInt8: w.bytes[0] = static_cast<std::uint8_t>(static_cast<std::int8_t>(std::clamp(r, -128.0, 127.0))); break;
    case ParamType::kUint16: { const auto v = static_cast<std::uint16_t>(std::clamp(r, 0.0, 65535.0)); std::memcpy(w.bytes, &v, 2); break; }
    case ParamType::kInt16: { const auto v = static_cast<std::int16_t>(std::clamp(r, -32768.0, 32767.0)); std::memcpy(w.bytes, &v, 2); break; }
    case ParamType::kUint32: { const auto v = static_cast<std::uint32_t>(std::clamp(r, 0.0, 4294967295.0)); std::memcpy(w.bytes, &v, 4); break; }
    default: { const auto v = static_cast<std::int32_t>(std::clamp(r, -2147483648.0, 2147483647.0)); std::memcpy(w.bytes, &v, 4); break; }
  }
  return w;
}

ParamValue decode_param_value(const std::vector<std::uint8_t>& p) {
  ParamValue v;
  if (p.size() < 25) return v;
  std::memcpy(v.wire.bytes, p.data(), 4);
  v.count = get<std::uint16_t>(p, 4);
  v.index = get<std::uint16_t>(p, 6);
  char id[17] = {};
  std::memcpy(id, p.data() + 8, 16);
  v.id = id;
  v.wire.type = static_cast<ParamType>(p[24]);
  return v;
}

std::vector<std::uint8_t> heartbeat_payload(std::uint8_t type, std::uint8_t autopilot, std::uint8_t base_mode,
                                            std::uint32_t custom_mode, std::uint8_t system_status) {
  std::vector<std::uint8_t> p(9, 0);
  put(p, 0, custom_mode);
  p[4] = type, p[5] = autopilot, p[6] = base_mode, p[7] = system_status, p[8] = 3;
  return p;
}

std::vector<std::uint8_t> command_long_payload(std::uint8_t target_sys, std::uint8_t target_comp, std::uint16_t command,
                                               const float (&params)[7], std::uint8_t confirmation) {
  std::vector<std::uint8_t> p(33, 0);
  for (int i = 0; i < 7; ++i) put(p, static_cast<std::size_t>(4 * i), params[i]);
  put(p, 28, command);
  p[30] = target_sys, p[31] = target_comp, p[32] = confirmation;
  return p;
}

std::vector<std::uint8_t> param_request_list_payload(std::uint8_t target_sys, std::uint8_t target_comp) {
  return {target_sys, target_comp};
}

std::vector<std::uint8_t> param_request_read_payload(std::uint8_t target_sys, std::uint8_t target_comp, std::string_view name,
                                                     std::int16_t index) {
  std::vector<std::uint8_t> p(20, 0);
  put(p, 0, static_cast<std::int16_t>(name.empty() ? index : -1));
  p[2] = target_sys, p[3] = target_comp;
  put_name(p, 4, name);
  return p;
}

std::vector<std::uint8_t> param_set_payload(std::uint8_t target_sys, std::uint8_t target_comp, std::string_view name,
                                            const ParamWire& value) {
  std::vector<std::uint8_t> p(23, 0);
  std::memcpy(p.data(), value.bytes, 4);
  p[4] = target_sys, p[5] = target_comp;
  put_name(p, 6, name);
  p[22] = static_cast<std::uint8_t>(value.type);
  return p;
}

std::vector<std::uint8_t> request_data_stream_payload(std::uint8_t target_sys, std::uint8_t target_comp, std::uint8_t stream_id,
                                                      std::uint16_t rate_hz, bool start) {
  std::vector<std::uint8_t> p(6, 0);
  put(p, 0, rate_hz);
  p[2] = target_sys, p[3] = target_comp, p[4] = stream_id, p[5] = start ? 1 : 0;
  return p;
}

std::vector<std::uint8_t> Sender::frame(std::uint32_t msgid, const std::vector<std::uint8_t>& payload) {
  return encode(version_, seq_++, sysid_, compid_, msgid, payload);
}

}  // namespace imucal::mavlink

#include "tlog_out.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "imucal/mavlink_messages.hpp"

namespace imucal::sim {
namespace {

template <class T>
void put(std::vector<std::uint8_t>& p, std::size_t off, T v) {
  std::memcpy(p.data() + off, &v, sizeof(T));
}

std::int16_t trunc16(double v) { return static_cast<std::int16_t>(std::clamp(std::trunc(v), -32768.0, 32767.0)); }

}  // namespace

std::string tlog_of(const std::vector<Sample>& s, std::optional<std::array<double, 3>> gps) {
  std::string out;
  mavlink::Sender vehicle(1, 1);
  vehicle.set_version(2);
  constexpr std::int64_t kEpoch_us = 1765000000000000;  // the host clock of the "recording"
  auto emit = [&](std::int64_t t_us, std::uint32_t id, const std::vector<std::uint8_t>& payload) {
    const std::uint64_t t = static_cast<std::uint64_t>(kEpoch_us + t_us);
    for (int k = 7; k >= 0; --k) out.push_back(static_cast<char>((t >> (8 * k)) & 0xFF));
    const auto f = vehicle.frame(id, payload);
    out.append(reinterpret_cast<const char*>(f.data()), f.size());
  };
  const std::size_t n = s.size() / 3;
  const std::int64_t t0 = n ? s[0].t_us : 0;
  emit(t0, 0, mavlink::heartbeat_payload(2, 12, 0x81, 0, 3));
  const std::vector<std::pair<std::string, float>> params = {
      {"CAL_ACC0_XOFF", 0}, {"CAL_ACC0_YOFF", 0}, {"CAL_ACC0_ZOFF", 0}, {"CAL_ACC0_XSCALE", 1}, {"CAL_ACC0_YSCALE", 1},
      {"CAL_ACC0_ZSCALE", 1}, {"CAL_MAG0_XOFF", 0}, {"CAL_MAG0_YOFF", 0}, {"CAL_MAG0_ZOFF", 0}, {"CAL_MAG0_XSCALE", 1},
      {"CAL_MAG0_YSCALE", 1}, {"CAL_MAG0_ZSCALE", 1}, {"SENS_BOARD_ROT", 0}, {"TC_A_ENABLE", 0}};
  for (std::size_t i = 0; i < params.size(); ++i) {
    std::vector<std::uint8_t> p(25, 0);
    const bool is_int = params[i].first == "SENS_BOARD_ROT" || params[i].first == "TC_A_ENABLE";
    const mavlink::ParamWire w = mavlink::encode_param(params[i].second, is_int ? mavlink::ParamType::kInt32 : mavlink::ParamType::kReal32,
                                                       mavlink::ParamEncoding::kBytewise);
    std::memcpy(p.data(), w.bytes, 4);
    put<std::uint16_t>(p, 4, static_cast<std::uint16_t>(params.size()));
    put<std::uint16_t>(p, 6, static_cast<std::uint16_t>(i));
    std::memcpy(p.data() + 8, params[i].first.data(), std::min<std::size_t>(16, params[i].first.size()));
    p[24] = static_cast<std::uint8_t>(w.type);
    emit(t0 + 1000 * static_cast<std::int64_t>(i + 1), 22, p);
  }
  std::int64_t next_second = t0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t t = s[i].t_us;
    if (t >= next_second) {
      emit(t, 0, mavlink::heartbeat_payload(2, 12, 0x81, 0, 3));
      next_second += 1000000;
      if (!gps) continue;
      const auto [lat_deg, lon_deg, alt_m] = *gps;
      std::vector<std::uint8_t> g(52, 0);
      put<std::uint64_t>(g, 0, static_cast<std::uint64_t>(t));
      put<std::int32_t>(g, 8, static_cast<std::int32_t>(std::lround(lat_deg * 1e7)));
      put<std::int32_t>(g, 12, static_cast<std::int32_t>(std::lround(lon_deg * 1e7)));
      put<std::int32_t>(g, 16, static_cast<std::int32_t>(std::lround(alt_m * 1e3)));
      g[28] = 3, g[29] = 12;
      emit(t, 24, g);
    }
    std::vector<std::uint8_t> p(24, 0);
    put<std::uint32_t>(p, 0, static_cast<std::uint32_t>((t - t0) / 1000 + 5000));
    const Vec3 &a = s[i].value, &gy = s[n + i].value, &m = s[2 * n + i].value;
    for (int k = 0; k < 3; ++k) {
      const auto o = static_cast<std::size_t>(2 * k);
      put<std::int16_t>(p, 4 + o, trunc16(a(k) * 1000.0 / 9.80665));  // PX4: a plain C cast
      put<std::int16_t>(p, 10 + o, trunc16(gy(k) * 1000.0));
      put<std::int16_t>(p, 16 + o, trunc16(m(k) * 1000.0));
    }
    emit(t, 26, p);
  }
  return out;
}

}  // namespace imucal::sim

#include "imucal/mavlink.hpp"

#include <algorithm>

namespace imucal::mavlink {

const std::vector<MessageInfo>& messages() {
  static const std::vector<MessageInfo> m = {
      {0, "HEARTBEAT", 50, 9, 9},           {2, "SYSTEM_TIME", 137, 12, 12},
      {20, "PARAM_REQUEST_READ", 214, 20, 20}, {21, "PARAM_REQUEST_LIST", 159, 2, 2},
      {22, "PARAM_VALUE", 220, 25, 25},     {23, "PARAM_SET", 168, 23, 23},
      {24, "GPS_RAW_INT", 24, 30, 52},      {26, "SCALED_IMU", 170, 22, 24},
      {27, "RAW_IMU", 144, 26, 29},         {30, "ATTITUDE", 39, 28, 28},
      {31, "ATTITUDE_QUATERNION", 246, 32, 48}, {33, "GLOBAL_POSITION_INT", 104, 28, 28},
      {66, "REQUEST_DATA_STREAM", 148, 6, 6}, {76, "COMMAND_LONG", 152, 33, 33},
      {77, "COMMAND_ACK", 143, 3, 10},      {105, "HIGHRES_IMU", 93, 62, 63},
      {116, "SCALED_IMU2", 76, 22, 24},     {129, "SCALED_IMU3", 46, 22, 24},
      {148, "AUTOPILOT_VERSION", 178, 60, 78}, {244, "MESSAGE_INTERVAL", 95, 6, 6},
      {253, "STATUSTEXT", 83, 51, 54},
  };
  return m;
}

const MessageInfo* message_info(std::uint32_t id) {
  for (const MessageInfo& m : messages())
    if (m.id == id) return &m;
  return nullptr;
}

std::uint16_t crc_accumulate(std::uint8_t b, std::uint16_t crc) {
  std::uint8_t tmp = static_cast<std::uint8_t>(b ^ (crc & 0xFF));
  tmp = static_cast<std::uint8_t>(tmp ^ (tmp << 4));
  return static_cast<std::uint16_t>((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4));
}

std::uint16_t crc(std::span<const std::uint8_t> bytes, std::uint16_t seed) {
  for (std::uint8_t b : bytes) seed = crc_accumulate(b, seed);
  return seed;
}

void Parser::feed(std::span<const std::uint8_t> bytes) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  consume();
}

void Parser::consume() {
  std::size_t i = 0;
  while (true) {
    // Find a start byte.
    std::size_t s = i;
    while (s < buf_.size() && buf_[s] != 0xFE && buf_[s] != 0xFD) ++s;
    skipped_bytes += s - i;
    i = s;
    if (i >= buf_.size()) break;
    const bool v2 = buf_[i] == 0xFD;
    const std::size_t hdr = v2 ? 10 : 6;
    if (buf_.size() - i < hdr) break;
    const std::uint8_t len = buf_[i + 1];
    const bool sig = v2 && (buf_[i + 2] & 0x01);
    const std::size_t total = hdr + len + 2 + (sig ? 13 : 0);
    if (buf_.size() - i < total) break;
    if (v2 && (buf_[i + 2] & ~0x01)) {  // an incompat flag we do not understand: drop
      ++bad_flags;
      ++i;
      continue;
    }
    const std::uint32_t id = v2 ? (buf_[i + 7] | (buf_[i + 8] << 8) | (static_cast<std::uint32_t>(buf_[i + 9]) << 16))
                                : buf_[i + 5];
    const MessageInfo* info = message_info(id);
    if (info == nullptr) {
      // Cannot check an unknown message: skip the frame by its length (v2), or the start byte (v1).
      ++unknown;
      i += v2 ? total : 1;
      continue;
    }
    std::uint16_t c = crc(std::span<const std::uint8_t>(buf_.data() + i + 1, hdr - 1 + len));
    c = crc_accumulate(info->crc_extra, c);
    const std::uint16_t got = static_cast<std::uint16_t>(buf_[i + hdr + len] | (buf_[i + hdr + len + 1] << 8));
    if (c != got) {
      ++bad_crc;
      ++i;  // resynchronise at the next start byte
      continue;
    }
    Frame f;
    f.version = v2 ? 2 : 1;
    f.len = len;
    f.signed_frame = sig;
    f.seq = buf_[i + (v2 ? 4 : 2)];
    f.sysid = buf_[i + (v2 ? 5 : 3)];
    f.compid = buf_[i + (v2 ? 6 : 4)];
    f.msgid = id;
    f.payload.assign(buf_.begin() + static_cast<std::ptrdiff_t>(i + hdr),
                     buf_.begin() + static_cast<std::ptrdiff_t>(i + hdr + len));
    if (f.payload.size() < info->len_v2) f.payload.resize(info->len_v2, 0);  // zero-extend
    ++frames;
    i += total;
    if (on_frame) on_frame(f);
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(i));
}

std::vector<std::uint8_t> encode(std::uint8_t version, std::uint8_t seq, std::uint8_t sysid, std::uint8_t compid,
                                 std::uint32_t msgid, std::span<const std::uint8_t> payload_in) {
  const MessageInfo* info = message_info(msgid);
  std::vector<std::uint8_t> payload(payload_in.begin(), payload_in.end());
  if (version == 2) {
    while (payload.size() > 1 && payload.back() == 0) payload.pop_back();
  } else if (info != nullptr && payload.size() > info->len_v1) {
    payload.resize(info->len_v1);
  }
  std::vector<std::uint8_t> f;
  if (version == 2) {
    f = {0xFD, static_cast<std::uint8_t>(payload.size()), 0, 0, seq, sysid, compid,
         static_cast<std::uint8_t>(msgid & 0xFF), static_cast<std::uint8_t>((msgid >> 8) & 0xFF),
         static_cast<std::uint8_t>((msgid >> 16) & 0xFF)};
  } else {
    f = {0xFE, static_cast<std::uint8_t>(payload.size()), seq, sysid, compid, static_cast<std::uint8_t>(msgid)};
  }
  f.insert(f.end(), payload.begin(), payload.end());
  std::uint16_t c = crc(std::span<const std::uint8_t>(f.data() + 1, f.size() - 1));
  c = crc_accumulate(info != nullptr ? info->crc_extra : 0, c);
  f.push_back(static_cast<std::uint8_t>(c & 0xFF));
  f.push_back(static_cast<std::uint8_t>(c >> 8));
  return f;
}

}  // namespace imucal::mavlink

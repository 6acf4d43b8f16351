#pragma once
/// @file mavlink.hpp
/// A small MAVLink 1/2 codec: the messages imucal needs (as MAVLink's
/// message_definitions/v1.0/common.xml defines them), a push
/// frame parser that resynchronises byte by byte, and an encoder. The tlog reader and the live
/// link use the same code.

#include <array>
#include <cstring>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/export.hpp"

namespace imucal::mavlink {

/// What imucal knows of a message: id, name, CRC_EXTRA, base (v1) and full (v2) length.
struct MessageInfo {
  std::uint32_t id;
  const char* name;
  std::uint8_t crc_extra;
  std::uint8_t len_v1;
  std::uint8_t len_v2;
};

/// Id, CRC extra and lengths of each message imucal knows (from common.xml); nullptr for an unknown id.
IMUCAL_EXPORT const MessageInfo* message_info(std::uint32_t id);
IMUCAL_EXPORT const std::vector<MessageInfo>& messages();

/// CRC-16/MCRF4XX ("X.25") accumulate.
IMUCAL_EXPORT std::uint16_t crc_accumulate(std::uint8_t byte, std::uint16_t crc);
IMUCAL_EXPORT std::uint16_t crc(std::span<const std::uint8_t> bytes, std::uint16_t seed = 0xFFFF);

/// One decoded frame; the payload is zero-extended to the message's full length.
struct Frame {
  std::uint8_t version = 2;  ///< 1 or 2
  std::uint8_t seq = 0, sysid = 0, compid = 0;
  std::uint32_t msgid = 0;
  std::uint8_t len = 0;      ///< payload length as sent
  bool signed_frame = false;
  std::vector<std::uint8_t> payload;  ///< at least the full length of a known message
};

/// Push parser: feed bytes in any chunking; frames with a good CRC come out through
/// `on_frame`. Bad CRCs, unknown messages and garbage are counted; parsing resumes at the
/// next start byte after the bad frame's start.
class IMUCAL_EXPORT Parser {
 public:
  std::function<void(const Frame&)> on_frame;
  void feed(std::span<const std::uint8_t> bytes);
  /// Counters for link health.
  std::uint64_t frames = 0, bad_crc = 0, unknown = 0, skipped_bytes = 0, bad_flags = 0;

 private:
  std::vector<std::uint8_t> buf_;
  void consume();
};

/// Encodes a frame (v1 or v2; v2 trims trailing zeros of the payload as senders do).
IMUCAL_EXPORT std::vector<std::uint8_t> encode(std::uint8_t version, std::uint8_t seq, std::uint8_t sysid,
                                               std::uint8_t compid, std::uint32_t msgid,
                                               std::span<const std::uint8_t> payload);

/// Little-endian field access into a payload.
template <class T>
T get(const std::vector<std::uint8_t>& p, std::size_t off) {
  T v{};
  if (off + sizeof(T) <= p.size()) std::memcpy(&v, p.data() + off, sizeof(T));
  return v;
}

}  // namespace imucal::mavlink

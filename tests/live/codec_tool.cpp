// Test helper for the codec-vs-pymavlink tests.
//   codec_tool decode < frames.bin   one JSON line per frame: header and the fields imucal reads
//   codec_tool encode > frames.bin   every message the session sends, v1 and v2; the intended
//                                    field values go to stderr as JSON lines
#include <cstdio>
#include <cstring>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "imucal/mavlink.hpp"
#include "imucal/mavlink_messages.hpp"

using namespace imucal::mavlink;
using nlohmann::json;

namespace {

json fields(const Frame& f) {
  const auto& p = f.payload;
  json j;
  switch (f.msgid) {
    case 0: j = {{"custom_mode", get<std::uint32_t>(p, 0)}, {"type", p[4]}, {"autopilot", p[5]}, {"base_mode", p[6]}, {"system_status", p[7]}}; break;
    case 22: {
      const ParamValue v = decode_param_value(p);
      std::uint32_t bits;
      std::memcpy(&bits, v.wire.bytes, 4);
      j = {{"param_id", v.id}, {"bits", bits}, {"param_type", static_cast<int>(v.wire.type)}, {"param_count", v.count}, {"param_index", v.index}};
      break;
    }
    case 26: case 116: case 129:
      j = {{"time_boot_ms", get<std::uint32_t>(p, 0)}};
      for (int k = 0; k < 9; ++k) j["v"].push_back(get<std::int16_t>(p, 4 + 2 * static_cast<std::size_t>(k)));
      j["temperature"] = get<std::int16_t>(p, 22);
      break;
    case 27:
      j = {{"time_usec", get<std::uint64_t>(p, 0)}};
      for (int k = 0; k < 9; ++k) j["v"].push_back(get<std::int16_t>(p, 8 + 2 * static_cast<std::size_t>(k)));
      j["id"] = p[26];
      j["temperature"] = get<std::int16_t>(p, 27);
      break;
    case 105:
      j = {{"time_usec", get<std::uint64_t>(p, 0)}};
      for (int k = 0; k < 13; ++k) j["f"].push_back(get<float>(p, 8 + 4 * static_cast<std::size_t>(k)));
      j["fields_updated"] = get<std::uint16_t>(p, 60);
      break;
    case 24:
      j = {{"time_usec", get<std::uint64_t>(p, 0)}, {"lat", get<std::int32_t>(p, 8)}, {"lon", get<std::int32_t>(p, 12)},
           {"alt", get<std::int32_t>(p, 16)}, {"fix_type", p[28]}, {"satellites_visible", p[29]}};
      break;
    case 77: j = {{"command", get<std::uint16_t>(p, 0)}, {"result", p[2]}}; break;
    case 148: j = {{"capabilities", get<std::uint64_t>(p, 0)}, {"flight_sw_version", get<std::uint32_t>(p, 16)}}; break;
    case 253: {
      char t[51] = {};
      std::memcpy(t, p.data() + 1, 50);
      j = {{"severity", p[0]}, {"text", t}};
      break;
    }
    default: break;
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "decode") {
    std::vector<std::uint8_t> in((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
    Parser parser;
    parser.on_frame = [](const Frame& f) {
      json j = {{"version", f.version}, {"seq", f.seq}, {"sysid", f.sysid}, {"compid", f.compid}, {"msgid", f.msgid}, {"len", f.len},
                {"fields", fields(f)}};
      std::cout << j.dump() << "\n";
    };
    parser.feed(in);
    std::cerr << json{{"frames", parser.frames}, {"bad_crc", parser.bad_crc}, {"unknown", parser.unknown}}.dump() << "\n";
    return 0;
  }
  if (mode == "encode") {
    std::vector<std::uint8_t> out;
    for (std::uint8_t version : {1, 2}) {
      Sender s(255, 190);
      s.set_version(version);
      auto emit = [&](std::uint32_t id, const std::vector<std::uint8_t>& payload, json expect) {
        auto f = s.frame(id, payload);
        out.insert(out.end(), f.begin(), f.end());
        expect["msgid"] = id;
        expect["version"] = version;
        std::cerr << expect.dump() << "\n";
      };
      emit(0, heartbeat_payload(6, 8, 0, 0, 4), {{"type", 6}, {"autopilot", 8}, {"base_mode", 0}, {"custom_mode", 0}, {"system_status", 4}});
      const float iv[7] = {26, 10000, 0, 0, 0, 0, 0};
      emit(76, command_long_payload(1, 1, kCmdSetMessageInterval, iv),
           {{"command", 511}, {"param1", 26.0}, {"param2", 10000.0}, {"target_system", 1}, {"target_component", 1}});
      const float rq[7] = {148, 0, 0, 0, 0, 0, 0};
      emit(76, command_long_payload(1, 1, kCmdRequestMessage, rq), {{"command", 512}, {"param1", 148.0}, {"target_system", 1}, {"target_component", 1}});
      emit(21, param_request_list_payload(1, 1), {{"target_system", 1}, {"target_component", 1}});
      emit(20, param_request_read_payload(1, 1, "CAL_ACC0_XOFF", 0), {{"param_id", "CAL_ACC0_XOFF"}, {"param_index", -1}});
      emit(20, param_request_read_payload(1, 1, "", 17), {{"param_id", ""}, {"param_index", 17}});
      emit(20, param_request_read_payload(1, 1, "ABCDEFGHIJKLMNOP", 0), {{"param_id", "ABCDEFGHIJKLMNOP"}, {"param_index", -1}});
      emit(23, param_set_payload(1, 1, "CAL_MAG0_XOFF", encode_param(-0.125, ParamType::kReal32, ParamEncoding::kBytewise)),
           {{"param_id", "CAL_MAG0_XOFF"}, {"param_value", -0.125}, {"param_type", 9}});
      // PX4 bytewise INT32: the int's bytes in the float field.
      emit(23, param_set_payload(1, 1, "CAL_ACC0_ID", encode_param(2818058, ParamType::kInt32, ParamEncoding::kBytewise)),
           {{"param_id", "CAL_ACC0_ID"}, {"int_bits", 2818058}, {"param_type", 6}});
      emit(23, param_set_payload(1, 1, "COMPASS_MOTCT", encode_param(2, ParamType::kInt8, ParamEncoding::kCCast)),
           {{"param_id", "COMPASS_MOTCT"}, {"param_value", 2.0}, {"param_type", 2}});
      emit(66, request_data_stream_payload(1, 1, 1, 50, true), {{"req_stream_id", 1}, {"req_message_rate", 50}, {"start_stop", 1}});
    }
    std::fwrite(out.data(), 1, out.size(), stdout);
    return 0;
  }
  std::cerr << "usage: codec_tool decode|encode\n";
  return 2;
}

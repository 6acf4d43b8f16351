// MAVLink's parameter protocol (common.xml PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_VALUE,
// PARAM_SET; docs/live.md, step 3): reading the whole list with retries,
// and writing calibration values with echo, retries and a final read-back.

#include <cmath>
#include <fmt/format.h>

#include "live/session_impl.hpp"

namespace imucal {
namespace {

constexpr std::int64_t kListTimeout_us = 5000000;   // QGC's initial PARAM_REQUEST_LIST timeout
constexpr std::int64_t kQuiet_us = 2000000;         // then re-request missing indices
constexpr std::int64_t kEcho_us = 1000000;          // wait for a PARAM_SET echo
constexpr int kMaxListRequests = 4, kMaxIndexTries = 5, kMaxWriteTries = 5;
constexpr std::size_t kPlausibleParams = 20000;     // PX4 and ArduPilot have a few thousand

bool same_value(double a, double b) {
  return a == b || std::abs(a - b) <= 1e-6 * std::max(1.0, std::max(std::abs(a), std::abs(b)));
}

}  // namespace

void Session::Impl::handle_param_value(const mavlink::Frame& f) {
  const mavlink::ParamValue v = mavlink::decode_param_value(f.payload);
  if (v.id.empty() || v.id == "_HASH_CHECK") return;  // PX4's cache hash is not a parameter
  params_last_us = now_us;
  Param& p = params[v.id];
  p.wire = v.wire;
  const double value = mavlink::decode_param(v.wire, encoding);
  params_view[v.id] = VehicleParam{value, static_cast<int>(v.wire.type)};
  if (v.index != 65535 && v.count > 0) {
    p.index = v.index;
    if (params_total == 0 || v.count != params_total) {
      params_total = v.count;
      have_index.assign(params_total, false);
      params_received = 0;
      for (const auto& [name, q] : params)
        if (q.index >= 0 && static_cast<std::size_t>(q.index) < params_total && !have_index[static_cast<std::size_t>(q.index)])
          have_index[static_cast<std::size_t>(q.index)] = true, ++params_received;
    }
    if (v.index < params_total && !have_index[v.index]) {
      have_index[v.index] = true;
      ++params_received;
    }
    if (!params_done && params_received == params_total) params_complete("");
  }
  // A write's echo (ArduPilot echoes with index −1, PX4 with the real index).
  for (PendingWrite& w : writes) {
    if (w.name != v.id) continue;
    if (write.state == WriteProgress::State::kWriting && !w.echoed && w.sent_us >= 0) {
      // Any answer counts as the echo; the read-back below compares the values.
      w.echoed = true;
      ++write.written;
      write.confirmed.push_back(w.name);
    } else if (write.state == WriteProgress::State::kVerifying && w.sent_us >= 0 && !w.verified) {
      w.verified = true;
      w.readback = value;
      ++write.verified;
    }
  }
}

void Session::Impl::params_complete(const std::string& why) {
  params_done = true;
  event(why.empty() ? fmt::format("read {} parameters", params_received) : why);
  build_decal();
  if (phase == SessionPhase::kParameters) advance_phase();
}

void Session::Impl::param_timers() {
  if (!opt.talk || vehicle_sys < 0 || params_done || !link_up) return;
  const auto ts = static_cast<std::uint8_t>(vehicle_sys), tc = static_cast<std::uint8_t>(vehicle_comp);
  if (params_started_us >= 0 && static_cast<double>(now_us - params_started_us) * 1e-6 > opt.params_timeout_s) {
    params_complete(fmt::format("parameter download stopped after {:.0f} s: {} of {} parameters arrived{}; going on with those",
                                opt.params_timeout_s, params_received, params_total,
                                params_total > kPlausibleParams ? fmt::format(" (the vehicle announces {}, more than any autopilot has)", params_total)
                                                                : std::string()));
    return;
  }
  if (params_received == 0) {
    if (now_us - params_request_us < kListTimeout_us) return;
    if (list_requests >= kMaxListRequests) {
      params_complete(fmt::format("the vehicle sent no parameters after {} requests: its calibration cannot be undone", list_requests));
      return;
    }
    send(21, mavlink::param_request_list_payload(ts, tc));
    params_request_us = now_us;
    ++list_requests;
    return;
  }
  // The list is streaming: once it pauses, ask for the missing indices, ten at a time.
  if (now_us - params_last_us < kQuiet_us || now_us - params_request_us < kQuiet_us) return;
  int asked = 0;
  bool any_left = false;
  for (std::size_t i = 0; i < params_total && asked < 10; ++i) {
    if (have_index[i]) continue;
    int& tries = index_tries[static_cast<int>(i)];
    if (tries >= kMaxIndexTries) continue;
    any_left = true;
    ++tries;
    ++asked;
    send(20, mavlink::param_request_read_payload(ts, tc, "", static_cast<std::int16_t>(i)));
  }
  params_request_us = now_us;
  if (!any_left)
    params_complete(fmt::format("{} of {} parameters arrived (the rest did not answer {} requests)", params_received,
                                params_total, kMaxIndexTries));
}

void Session::Impl::write_timers() {
  using S = WriteProgress::State;
  if (write.state != S::kWriting && write.state != S::kVerifying) return;
  if (!link_up) return;  // resumes when the link is back
  const auto ts = static_cast<std::uint8_t>(vehicle_sys), tc = static_cast<std::uint8_t>(vehicle_comp);
  if (write.state == S::kWriting) {
    bool all = true;
    int inflight = 0;
    for (PendingWrite& w : writes) {
      if (w.echoed) continue;
      all = false;
      if (w.sent_us >= 0 && now_us - w.sent_us < kEcho_us) {
        ++inflight;
        continue;
      }
      if (w.tries >= kMaxWriteTries) {
        write.state = S::kFailed;
        write.message = fmt::format("{}: no echo after {} tries (unknown name, wrong type, or the vehicle signs its link)",
                                    w.name, w.tries);
        event("write failed: " + write.message);
        return;
      }
      if (inflight >= 4) continue;  // a few at a time: USB is fast, radios are not
      send(23, mavlink::param_set_payload(ts, tc, w.name, w.wire));
      w.sent_us = now_us;
      ++w.tries;
      ++inflight;
    }
    if (all) {
      write.state = S::kVerifying;
      for (PendingWrite& w : writes) w.sent_us = -1, w.tries = 0;
    }
    return;
  }
  // Verifying: read every value back by name.
  bool all = true;
  for (PendingWrite& w : writes) {
    if (w.verified) continue;
    all = false;
    if (w.sent_us >= 0 && now_us - w.sent_us < kEcho_us) continue;
    if (w.tries >= kMaxWriteTries) {
      write.state = S::kFailed;
      write.message = w.name + ": no answer to the read-back";
      event("write failed: " + write.message);
      return;
    }
    send(20, mavlink::param_request_read_payload(ts, tc, w.name, -1));
    w.sent_us = now_us;
    ++w.tries;
  }
  if (!all) return;
  write.mismatches.clear();
  for (const PendingWrite& w : writes) {
    // Compare what the vehicle holds with what its storage type can hold of our value.
    const double expect = mavlink::decode_param(w.wire, encoding);
    if (!same_value(w.readback, expect))
      write.mismatches.push_back(fmt::format("{}: wrote {:.9g}, vehicle has {:.9g}", w.name, expect, w.readback));
  }
  write.state = write.mismatches.empty() ? S::kDone : S::kFailed;
  write.message = write.mismatches.empty()
                      ? fmt::format("wrote {} parameters, all read back equal", writes.size())
                      : fmt::format("{} of {} parameters read back different", write.mismatches.size(), writes.size());
  event(write.message);
}

}  // namespace imucal

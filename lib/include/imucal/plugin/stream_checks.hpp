#pragma once
// The checks every reader applies to a stream before its samples reach the sink, in one place
// so that CSV, ULog, DataFlash and tlog say the same things:
// - time must rise: a reading whose time repeats or goes backwards is dropped (a log whose data
//   section repeats would otherwise count every sample twice and double the rate);
// - non-finite readings are counted and dropped;
// - at the end, the rate of what was kept is compared with the fastest stream of the same kind
//   and with any rate the source claims (a 1 Hz copy must not pass for the full-rate stream).
// It sits between a reader and its sink (a SampleSink that forwards everything).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/export.hpp"
#include "imucal/sample_sink.hpp"

namespace imucal::plugin {

class IMUCAL_EXPORT StreamChecks final : public SampleSink {
 public:
  /// `position_unit` names what at() counts in messages: "byte" (binary logs) or "line".
  explicit StreamChecks(SampleSink& out, const char* position_unit = "byte") : out_(out), unit_(position_unit) {}

  /// Where the data being decoded now starts (a file offset or a line number), for messages.
  void at(std::uint64_t position) { position_ = position; }
  /// True when `s` is finite and later than the last kept sample of its stream (it is then
  /// counted as kept); otherwise the drop is counted, and the first few are reported.
  /// Inline: it runs for every sample of every reader.
  bool admit(const Sample& s) {
    Stream& st = stream(s.id);
    if (!s.value.allFinite()) {
      if (st.not_finite++ == 0) st.first_not_finite_at = position_;
      return false;
    }
    if (st.kept > 0 && s.t_us <= st.last_us) {
      reject_time(st, s);
      return false;
    }
    if (st.kept++ == 0) st.first_us = s.t_us;
    st.last_us = s.t_us;
    return true;
  }
  /// A rate the source states for stream `id` (e.g. tlog MESSAGE_INTERVAL), Hz.
  void claim_rate(SensorId id, double rate_hz, std::string_view source);
  /// Summaries: drops per stream, rates far below the kind's fastest stream or the claim.
  void finish();

  /// Samples kept, and their rate over the kept span (Hz; 0 under two samples).
  std::uint64_t kept(SensorId id) const;
  double rate_hz(SensorId id) const;

  void on_format(std::string_view f) override { out_.on_format(f); }
  void on_sample(const Sample& s) override {
    if (admit(s)) out_.on_sample(s);
  }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) on_sample(s);
  }
  void on_size_hint(std::size_t n) override { out_.on_size_hint(n); }
  void on_feature(const GivenFeature& f) override { out_.on_feature(f); }
  void on_stream(const StreamInfo& info) override;
  void on_fix(const GeoFix& f) override { out_.on_fix(f); }
  void on_temperature(const TemperatureReading& r) override { out_.on_temperature(r); }
  void on_baro(const BaroReading& r) override { out_.on_baro(r); }
  void on_attitude(const AttitudeSample& a) override { out_.on_attitude(a); }
  void on_current(const CurrentSample& c) override { out_.on_current(c); }
  void on_throttle(const ThrottleSample& t) override { out_.on_throttle(t); }
  void on_info(std::string_view k, std::string_view v) override { out_.on_info(k, v); }
  void on_param(std::string_view n, double v) override { out_.on_param(n, v); }
  void on_error(std::string_view m, bool recoverable) override { out_.on_error(m, recoverable); }

 private:
  struct Stream {
    std::string label;  // "accel" (CSV), "accel1 (sensor_accel #0)" (logs)
    std::uint64_t kept = 0, not_finite = 0, out_of_order = 0;
    std::int64_t first_us = 0, last_us = 0;
    std::uint64_t first_not_finite_at = 0, first_out_of_order_at = 0;
    double claimed_hz = 0;
    std::string claim_source;
  };
  Stream& stream(SensorId id) {
    auto& v = streams_[static_cast<int>(id.kind) < 2 ? static_cast<int>(id.kind) : 2];
    const auto i = static_cast<std::size_t>(id.instance);  // a negative one is huge: grow() clamps it
    return i < v.size() ? v[i] : grow(id);
  }
  Stream& grow(SensorId id);
  const Stream* find(SensorId id) const;
  void reject_time(Stream& st, const Sample& s);

  SampleSink& out_;
  const char* unit_;
  std::uint64_t position_ = 0;
  std::vector<Stream> streams_[3];  // by kind, then instance
};

}  // namespace imucal::plugin

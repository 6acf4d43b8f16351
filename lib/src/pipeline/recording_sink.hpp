#pragma once
// The sink the read stage fills: each stream's samples in their own vector as they arrive (no
// regrouping), or only running statistics when samples are not kept (memory stays flat).

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <span>
#include <string_view>
#include <string>
#include <utility>
#include <vector>

#include "imucal/pipeline.hpp"

namespace imucal::detail {

class RecordingSink final : public SampleBuffer {
 public:
  explicit RecordingSink(bool keep) : keep_(keep) {}
  RecordingSink(const RecordingSink&) = delete;  // holds pointers into its own maps
  RecordingSink& operator=(const RecordingSink&) = delete;
  void on_sample(const Sample& s) override { add(s); }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) add(s);
  }
  void on_size_hint(std::size_t n) override { hint_ = n; }
  // Temperatures change slowly: readings are averaged over half a second (a 1 kHz log keeps two
  // a second, and the thermometer's own noise averages out). Kept for listings too.
  void on_temperature(const TemperatureReading& r) override {
    if (!std::isfinite(r.temp_degc)) return;
    TempAverage& a = slot(temp_avg_, direct_temps_, stream_key(r.id));  // a reading per sample: no map look-up
    if (a.seen && r.t_us <= a.last_us) return;
    a.seen = true;
    if (a.n == 0) a.first_us = r.t_us, a.id = r.id;
    a.last_us = r.t_us;
    const double since_us = static_cast<double>(r.t_us) - static_cast<double>(a.first_us);  // no int64 overflow
    a.t_sum += since_us;
    a.temp_sum += r.temp_degc;
    ++a.n;
    if (since_us >= 500000) flush(a);
  }
  void on_baro(const BaroReading& r) override {
    if (!keep_ || !std::isfinite(r.pressure_pa) || !std::isfinite(r.temp_degc)) return;
    std::vector<BaroReading>& v = baros_[r.instance];
    if (!v.empty() && r.t_us <= v.back().t_us) return;
    v.push_back(r);
  }
  // Every attitude source apart (ATT and AHR2 interleaved would be two estimates in one
  // track); the best is chosen at the end (attitude_source_rank). One current source: the first
  // battery message kind seen.
  void on_attitude(const AttitudeSample& a) override {
    AttitudeSlot& s = attitude_slot(a.source);
    ++*s.count;  // counted for --list, kept or not
    if (!keep_ || !a.body_to_ned.coeffs().allFinite()) return;
    if (s.kept == nullptr) s.kept = &attitudes_[s.source];
    std::vector<AttitudeSample>& v = *s.kept;
    if (!v.empty() && a.t_us <= v.back().t_us) return;
    v.push_back(a);
  }
  void on_current(const CurrentSample& c) override {
    ++counter(&current_count_, "battery current");
    if (!keep_ || !std::isfinite(c.current_a) || (!current_.empty() && c.t_us <= current_.back().t_us)) return;
    current_.push_back(c);
  }
  void on_throttle(const ThrottleSample& t) override {
    ++counter(&throttle_count_, "throttle");
    if (!keep_ || !std::isfinite(t.throttle) || (!throttle_.empty() && t.t_us <= throttle_.back().t_us)) return;
    throttle_.push_back(t);
  }
  /// The preferred attitude source's samples (moved out) and its name ("" when none).
  std::pair<std::vector<AttitudeSample>, std::string> take_attitude() {
    auto best = attitudes_.end();
    for (auto it = attitudes_.begin(); it != attitudes_.end(); ++it)
      if (it->second.size() >= 2 && (best == attitudes_.end() || attitude_source_rank(it->first) < attitude_source_rank(best->first)))
        best = it;
    if (best == attitudes_.end()) return {};
    return {std::move(best->second), best->first};
  }
  std::vector<ThrottleSample>& throttle() { return throttle_; }
  /// Messages per flight input ("attitude ATT", "battery current", "throttle"), also without keep.
  const std::map<std::string, std::size_t>& flight_inputs() const { return flight_inputs_; }
  std::vector<CurrentSample>& current() { return current_; }
  std::map<StreamKey, std::vector<TemperatureReading>>& temperatures() {
    for (auto& [k, a] : temp_avg_) flush(a);
    return temperatures_;
  }
  std::map<int, std::vector<BaroReading>>& baros() { return baros_; }
  std::map<StreamKey, std::vector<Sample>>& streams() { return streams_; }
  std::map<StreamKey, StreamSummary>& summaries() { return summaries_; }
  std::size_t count() const { return count_; }

 private:
  // Interleaved topics switch stream every sample: the first instances of each kind by index
  // (a pointer table), only others by a map search.
  static constexpr int kDirect = 16;
  template <class T>
  using Direct = std::array<std::array<T*, kDirect>, 3>;
  template <class T>
  static T& slot(std::map<StreamKey, T>& all, Direct<T>& direct, const StreamKey& k) {
    const bool small = static_cast<unsigned>(k.first) < 3 && static_cast<unsigned>(k.second) < static_cast<unsigned>(kDirect);
    T** p = small ? &direct[static_cast<std::size_t>(k.first)][static_cast<std::size_t>(k.second)] : nullptr;
    return p != nullptr && *p != nullptr ? **p : find_slot(all, p, k);
  }
  // The map search, out of line: the per-sample callers stay small.
  template <class T>
  [[gnu::noinline]] static T& find_slot(std::map<StreamKey, T>& all, T** direct, const StreamKey& k) {
    T& t = all[k];
    if (direct != nullptr) *direct = &t;
    return t;
  }
  // A message per attitude or current: its counter and track found once, not by building a
  // key string and searching a map each time (std::map's elements stay where they are).
  struct AttitudeSlot {
    std::string source;
    std::size_t* count = nullptr;
    std::vector<AttitudeSample>* kept = nullptr;  // made at the first kept sample
  };
  AttitudeSlot& attitude_slot(std::string_view source) {
    for (AttitudeSlot& s : attitude_slots_)
      if (s.source == source) return s;
    return attitude_slots_.emplace_back(AttitudeSlot{std::string(source), &flight_inputs_["attitude " + std::string(source)], nullptr});
  }
  std::size_t& counter(std::size_t** cached, const char* name) {
    if (*cached == nullptr) *cached = &flight_inputs_[name];
    return **cached;
  }
  void add(const Sample& s) {
    ++count_;
    const StreamKey k = stream_key(s.id);
    if (!keep_) {
      slot(summaries_, direct_summaries_, k).add(s);
      return;
    }
    keep(s, k);
  }
  // Out of line: the listing's path above stays small (no registers saved for a reallocation).
  [[gnu::noinline]] void keep(const Sample& s, const StreamKey& k) {
    std::vector<Sample>& v = slot(streams_, direct_streams_, k);
    if (v.empty() && hint_ > 0) v.reserve(hint_);
    v.push_back(s);
  }
  struct TempAverage {
    SensorId id;
    std::int64_t first_us = 0, last_us = 0;
    double t_sum = 0, temp_sum = 0;
    std::size_t n = 0;
    bool seen = false;
  };
  [[gnu::noinline]] void flush(TempAverage& a) {
    if (a.n == 0) return;
    const double n = static_cast<double>(a.n);
    const double mid_us = static_cast<double>(a.first_us) + a.t_sum / n;
    temperatures_[stream_key(a.id)].push_back({static_cast<std::int64_t>(std::clamp(mid_us, -9.2e18, 9.2e18)), a.id, a.temp_sum / n});
    a.n = 0, a.t_sum = 0, a.temp_sum = 0;
  }
  std::map<StreamKey, TempAverage> temp_avg_;
  bool keep_;
  std::map<std::string, std::size_t> flight_inputs_;
  std::size_t hint_ = 0, count_ = 0;
  std::map<StreamKey, std::vector<Sample>> streams_;
  std::map<StreamKey, StreamSummary> summaries_;
  std::map<StreamKey, std::vector<TemperatureReading>> temperatures_;
  std::map<int, std::vector<BaroReading>> baros_;
  std::map<std::string, std::vector<AttitudeSample>> attitudes_;
  std::vector<CurrentSample> current_;
  std::vector<ThrottleSample> throttle_;
  Direct<std::vector<Sample>> direct_streams_{};
  Direct<StreamSummary> direct_summaries_{};
  Direct<TempAverage> direct_temps_{};
  std::vector<AttitudeSlot> attitude_slots_;
  std::size_t *current_count_ = nullptr, *throttle_count_ = nullptr;
};

}  // namespace imucal::detail

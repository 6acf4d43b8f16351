#include "imucal/plugin/stream_checks.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace imucal::plugin {
namespace {

// Drops reported one by one per stream; the rest are counted in the summary.
constexpr std::uint64_t kReportedDrops = 3;
// A stream under this fraction of the fastest stream of its kind is a low-rate copy.
constexpr double kSlowFraction = 0.1;
// A kept rate outside [claim/2, 2·claim] contradicts the rate the source states.
constexpr double kClaimFactor = 2.0;

double rate_of(std::uint64_t n, std::int64_t first_us, std::int64_t last_us) {
  if (n < 2 || last_us <= first_us) return 0.0;
  return static_cast<double>(n - 1) / (static_cast<double>(last_us - first_us) * 1e-6);
}

// "1000", "48.9", "0.996": three significant digits without an exponent.
std::string hz(double v) { return v >= 100 ? fmt::format("{:.0f}", v) : fmt::format("{:.3g}", v); }

}  // namespace

StreamChecks::Stream& StreamChecks::grow(SensorId id) {
  auto& v = streams_[std::min<int>(static_cast<int>(id.kind), 2)];
  const std::size_t i = static_cast<std::size_t>(std::clamp(id.instance, 0, 65535));
  if (i >= v.size()) {
    const std::size_t old = v.size();
    v.resize(i + 1);
    for (std::size_t k = old; k < v.size(); ++k) v[k].label = std::string(to_string(id.kind));
  }
  return v[i];
}

const StreamChecks::Stream* StreamChecks::find(SensorId id) const {
  const auto& v = streams_[std::min<int>(static_cast<int>(id.kind), 2)];
  const std::size_t i = static_cast<std::size_t>(std::clamp(id.instance, 0, 65535));
  return i < v.size() ? &v[i] : nullptr;
}

void StreamChecks::on_stream(const StreamInfo& info) {
  stream(info.id).label = fmt::format("{}{} ({}{})", to_string(info.id.kind), info.id.instance, info.source,
                                      info.source_instance ? fmt::format(" #{}", info.source_instance) : std::string());
  out_.on_stream(info);
}

void StreamChecks::reject_time(Stream& st, const Sample& s) {
  if (st.out_of_order++ == 0) st.first_out_of_order_at = position_;
  if (st.out_of_order > kReportedDrops) return;
  out_.on_error(fmt::format("{} {}: {} time {} ({} us after {} us); reading dropped", unit_, position_, st.label,
                            s.t_us == st.last_us ? "repeats" : "goes backwards", s.t_us, st.last_us),
                true);
}

void StreamChecks::claim_rate(SensorId id, double rate_hz, std::string_view source) {
  if (!(rate_hz > 0) || rate_hz > 1e7) return;
  Stream& st = stream(id);
  st.claimed_hz = rate_hz;
  st.claim_source = std::string(source);
}

std::uint64_t StreamChecks::kept(SensorId id) const {
  const Stream* st = find(id);
  return st ? st->kept : 0;
}

double StreamChecks::rate_hz(SensorId id) const {
  const Stream* st = find(id);
  return st ? rate_of(st->kept, st->first_us, st->last_us) : 0.0;
}

void StreamChecks::finish() {
  for (const auto& kind : streams_) {
    const Stream* fastest = nullptr;
    double fastest_hz = 0;
    for (const Stream& st : kind) {
      const double r = rate_of(st.kept, st.first_us, st.last_us);
      if (r > fastest_hz) fastest_hz = r, fastest = &st;
    }
    for (const Stream& st : kind) {
      const std::uint64_t seen = st.kept + st.not_finite + st.out_of_order;
      if (seen == 0) continue;
      const double r = rate_of(st.kept, st.first_us, st.last_us);
      if (st.out_of_order > kReportedDrops) {
        out_.on_error(fmt::format("{}: {} readings whose time repeats or goes backwards dropped in all (first at {} {}); "
                                  "the data may be recorded twice, the rate counts only the {} in time order",
                                  st.label, st.out_of_order, unit_, st.first_out_of_order_at, st.kept),
                      true);
      }
      if (st.not_finite > 0) {
        out_.on_error(fmt::format("{}: {} of {} readings ({:.1f} %) are not finite (NaN or Inf) and were dropped (first at {} {}); "
                                  "the rate counts only the {} finite ones",
                                  st.label, st.not_finite, seen, 100.0 * static_cast<double>(st.not_finite) / static_cast<double>(seen),
                                  unit_, st.first_not_finite_at, st.kept),
                      true);
      }
      if (fastest != nullptr && &st != fastest && r < kSlowFraction * fastest_hz) {
        out_.on_error(fmt::format("{}: {} readings at {} Hz, far below the {} Hz of {}: a low-rate copy, not the "
                                  "full-rate stream",
                                  st.label, st.kept, hz(r), hz(fastest_hz), fastest->label),
                      true);
      }
      if (st.claimed_hz > 0 && st.kept >= 2 && (r < st.claimed_hz / kClaimFactor || r > st.claimed_hz * kClaimFactor)) {
        out_.on_error(fmt::format("{}: {} readings at {} Hz, but {} claims {} Hz", st.label, st.kept, hz(r),
                                  st.claim_source, hz(st.claimed_hz)),
                      true);
      }
    }
  }
}

}  // namespace imucal::plugin

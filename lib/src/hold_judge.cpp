// One low-variance run judged: trimmed to its still core, split where it rotates, refused
// when it is a slow turn or too short. Every end says why it is where it is.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "detail/hold_state.hpp"
#include "detail/robust_stats.hpp"

namespace imucal {
namespace {

Vec3 mean_of(std::span<const Sample> s, std::size_t a, std::size_t b) {
  Vec3 m = Vec3::Zero();
  const Vec3 ref = s[a].value;  // shifted: raw counts would lose the small differences
  for (std::size_t q = a; q <= b; ++q) m += s[q].value - ref;
  return Vec3(ref + m / static_cast<double>(b - a + 1));
}

// The longest run of ok[i], bridging gaps of at most `gap` samples.
std::optional<std::pair<std::size_t, std::size_t>> longest_run(const std::vector<char>& ok, std::size_t gap) {
  std::optional<std::pair<std::size_t, std::size_t>> best, cur;
  for (std::size_t i = 0; i < ok.size(); ++i) {
    if (!ok[i]) continue;
    if (cur && i - cur->second <= gap + 1) {
      cur->second = i;
    } else {
      cur = std::make_pair(i, i);
    }
    if (!best || cur->second - cur->first > best->second - best->first) best = cur;
  }
  return best;
}

struct Core {
  std::size_t a = 0, b = 0;
  HoldEdge begin_cut = HoldEdge::kAccelMotion, end_cut = HoldEdge::kAccelMotion;
  std::optional<Vec3> gyro_bias;
};

}  // namespace

namespace detail {

// Trims [core.a, core.b] to where the smoothed, bias-removed gyro stays at the run's own
// level (hand tremor and sway included); false when nothing is left.
bool trim_by_gyro(const HoldTracker::State& st, std::span<const Sample> accel, std::span<const Sample> gyro,
                  Core* core) {
  if (st.gyro_means.empty() || !(st.det.gyro_noise_threshold > 0)) return true;
  const auto half_us = static_cast<std::int64_t>(st.o.gyro_smooth_s * 5e5);
  const std::vector<Vec3> sm = st.gyro_means.means_at(gyro, accel.subspan(core->a, core->b - core->a + 1), half_us);
  const Vec3 bias = median_per_axis(sm);
  if (!bias.allFinite()) return true;
  std::vector<double> r(sm.size());
  for (std::size_t i = 0; i < sm.size(); ++i) r[i] = sm[i].allFinite() ? (sm[i] - bias).norm() : 0.0;
  std::vector<double> tmp = r;
  const double level = median_inplace(tmp);
  for (double& x : tmp) x = std::abs(x - level);
  const double spread = 1.4826 * median_inplace(tmp);
  const double thr = std::max(level + st.o.gyro_sigma_factor * spread, st.det.gyro_noise_threshold);
  std::vector<char> ok(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) ok[i] = r[i] <= thr;
  const std::size_t gap = static_cast<std::size_t>(std::lround(0.1 / std::max(st.dt_s, 1e-6)));
  const auto run = longest_run(ok, gap);
  if (!run) return false;
  if (run->first > 0) core->begin_cut = HoldEdge::kGyroMotion;
  if (run->second + 1 < r.size()) core->end_cut = HoldEdge::kGyroMotion;
  std::vector<Vec3> kept(sm.begin() + static_cast<std::ptrdiff_t>(run->first),
                         sm.begin() + static_cast<std::ptrdiff_t>(run->second + 1));
  core->gyro_bias = median_per_axis(kept);
  core->b = core->a + run->second;
  core->a += run->first;
  return true;
}

// Trims the ends whose short mean leaves the core's median by more than the allowance.
void trim_by_accel(const HoldTracker::State& st, std::span<const Sample> accel, Core* core) {
  const std::size_t m = std::max<std::size_t>(3, static_cast<std::size_t>(std::lround(0.1 / std::max(st.dt_s, 1e-6))));
  if (core->b - core->a + 1 < 4 * m) return;
  std::vector<Vec3> v;
  v.reserve(core->b - core->a + 1);
  for (std::size_t q = core->a; q <= core->b; ++q) v.push_back(accel[q].value);
  const Vec3 med = median_per_axis(v);
  const double half_range = st.reading_scale(med);
  const double allowed = std::max(6.0 * std::sqrt(st.det.noise_floor / static_cast<double>(m)),
                                  half_range * std::sin(st.o.max_drift_deg * M_PI / 180.0));
  const std::size_t step = std::max<std::size_t>(1, m / 2);
  while (core->b - core->a + 1 >= 2 * m && (mean_of(accel, core->a, core->a + m - 1) - med).norm() > allowed) {
    core->a += step;
    core->begin_cut = HoldEdge::kAccelShift;
  }
  while (core->b - core->a + 1 >= 2 * m && (mean_of(accel, core->b - m + 1, core->b) - med).norm() > allowed) {
    core->b -= step;
    core->end_cut = HoldEdge::kAccelShift;
  }
  // Then single samples: an abrupt move's first readings already leave the noise.
  const Vec3 mu = mean_of(accel, core->a, core->b);
  const double one = 3.0 * std::sqrt(st.det.noise_floor);  // p ≈ 1e-5 for a still sample
  while (core->b - core->a + 1 >= 2 * m && (accel[core->a].value - mu).norm() > one) {
    ++core->a;
    core->begin_cut = HoldEdge::kAccelShift;
  }
  while (core->b - core->a + 1 >= 2 * m && (accel[core->b].value - mu).norm() > one) {
    --core->b;
    core->end_cut = HoldEdge::kAccelShift;
  }
}

}  // namespace detail

double HoldTracker::State::reading_scale(const Vec3& reading) const {
  // About g in the data's own units: half the per-axis range of still readings. Live, the
  // first holds have not spanned that range yet; there the data are in m/s², so |reading|.
  const double half_range = lo.allFinite() ? ((hi - lo) / 2).maxCoeff() : 0.0;
  if (fixed_floors) return half_range;
  return half_range < 0.5 * reading.norm() ? reading.norm() : half_range;
}

std::vector<StaticInterval> HoldTracker::State::judge(std::span<const Sample> accel, std::span<const Sample> gyro,
                                                      std::size_t a, std::size_t b, bool open_end, bool record) {
  std::vector<StaticInterval> out;
  auto reject = [&](std::size_t x, std::size_t y, HoldRejection why, std::string text) {
    if (!record) return;
    det.rejected.push_back({accel[x].t_us, accel[y].t_us, why, std::move(text)});
    (why == HoldRejection::kShort ? det.rejected_short : why == HoldRejection::kRotating ? det.rejected_drift
                                                                                        : det.rejected_gyro)++;
  };
  Core core{a, b, a == 0 ? HoldEdge::kRecordingEdge : HoldEdge::kAccelMotion,
            open_end || b + 1 >= accel.size() ? HoldEdge::kRecordingEdge : HoldEdge::kAccelMotion, std::nullopt};
  if (!detail::trim_by_gyro(*this, accel, gyro, &core)) {
    reject(a, b, HoldRejection::kShort, "the gyro saw motion throughout");
    return out;
  }
  std::optional<Vec3> ref = bias_ref;
  if (!ref && !hold_biases.empty()) ref = detail::median_per_axis(hold_biases);
  if (core.gyro_bias && ref && (*core.gyro_bias - *ref).norm() > o.gyro_turn_factor * det.gyro_noise_threshold) {
    reject(core.a, core.b, HoldRejection::kTurning,
           fmt::format("turning: the gyro's mean rate differs from the other holds' by {:.3g} (limit {:.3g})",
                       (*core.gyro_bias - *ref).norm(), o.gyro_turn_factor * det.gyro_noise_threshold));
    return out;
  }
  // Split where the block means leave the segment's first block by more than the allowance:
  // a low-variance run may hold a pose, then turn slowly, then hold another.
  const std::size_t block = std::max<std::size_t>(8, w / 4);
  const double half_range = reading_scale(accel[(core.a + core.b) / 2].value);
  const double sin_drift = std::sin(o.max_drift_deg * M_PI / 180.0);
  const double allowed = std::max(6.0 * std::sqrt(2.0 * det.noise_floor / static_cast<double>(block)), half_range * sin_drift);
  auto emit = [&](std::size_t x0, std::size_t y0, HoldEdge begin_cut0, HoldEdge end_cut0) {
    Core seg_core{x0, y0, begin_cut0, end_cut0, std::nullopt};
    detail::trim_by_accel(*this, accel, &seg_core);
    const std::size_t x = seg_core.a, y = seg_core.b;
    const HoldEdge begin_cut = seg_core.begin_cut, end_cut = seg_core.end_cut;
    const double dur_s = static_cast<double>(accel[y].t_us - accel[x].t_us) * 1e-6;
    if (dur_s < o.min_hold_s || y - x + 1 < 8) {
      reject(x, y, HoldRejection::kShort, fmt::format("still for {:.2f} s (at least {:.2f} s)", dur_s, o.min_hold_s));
      return;
    }
    const std::size_t qn = std::max<std::size_t>(1, (y - x + 1) / 4);
    const double drift = (mean_of(accel, y - qn + 1, y) - mean_of(accel, x, x + qn - 1)).norm();
    const double noise = std::sqrt(2.0 * det.noise_floor / static_cast<double>(qn));
    if (drift > std::max(6.0 * noise, half_range * sin_drift)) {
      reject(x, y, HoldRejection::kRotating, "the reading rotated during the hold (a slow turn)");
      return;
    }
    out.push_back({x, y, accel[x].t_us, accel[y].t_us, accel[a].t_us, accel[b].t_us, begin_cut, end_cut});
  };
  std::size_t seg = core.a;
  HoldEdge seg_cut = core.begin_cut;
  if (core.b - core.a + 1 >= block) {
    Vec3 ref_mean = mean_of(accel, core.a, core.a + block - 1);
    for (std::size_t q = core.a + block; q + block - 1 <= core.b; q += block) {
      const Vec3 m = mean_of(accel, q, q + block - 1);
      if ((m - ref_mean).norm() <= allowed) continue;
      emit(seg, q - 1, seg_cut, HoldEdge::kRotation);
      seg = q, seg_cut = HoldEdge::kRotation, ref_mean = m;
    }
  }
  emit(seg, core.b, seg_cut, core.end_cut);
  if (record) {
    for (const StaticInterval& iv : out) det.intervals.push_back(iv);
    if (!out.empty() && core.gyro_bias) hold_biases.push_back(*core.gyro_bias);
  }
  return out;
}

}  // namespace imucal

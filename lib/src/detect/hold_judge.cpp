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

struct Core {
  std::size_t a = 0, b = 0;
  HoldEdge begin_cut = HoldEdge::kAccelMotion, end_cut = HoldEdge::kAccelMotion;
  std::optional<Vec3> gyro_bias;
};

}  // namespace

namespace detail {

// The still cores of the run [a, b]: where the low-passed, bias-removed gyro stays below the
// still rate (rad/s gyros) or the run's own level (raw counts), short gaps bridged.
std::vector<Core> cores_by_gyro(const HoldTracker::State& st, std::span<const Sample> accel,
                                std::span<const Sample> gyro, const Core& run) {
  if (st.gyro_means.empty() || !(st.det.gyro_noise_threshold > 0)) return {run};
  const std::vector<Vec3> sm = st.gyro_means.means_at(gyro, accel.subspan(run.a, run.b - run.a + 1), st.o.gyro_smooth_s);
  Vec3 bias = median_per_axis(sm);
  if (!bias.allFinite()) return {run};
  const bool rps = st.bias_ref ? st.bias_ref->norm() < 5 : bias.norm() < 5;
  std::vector<double> r(sm.size());
  auto residuals = [&](const Vec3& b) {
    for (std::size_t i = 0; i < sm.size(); ++i) r[i] = sm[i].allFinite() ? (sm[i] - b).norm() : INFINITY;
  };
  // In rad/s the still rate is physical (white noise of Pixhawk gyros low-passed like this is
  // under 0.05 deg/s, and the raw floor would count hand tremor as noise).
  double thr = st.det.gyro_noise_threshold;
  if (rps) {
    thr = st.o.gyro_still_dps * M_PI / 180;
    // The bias: of the other holds, refined on this run's samples near it (it drifts slowly).
    const Vec3 ref = st.bias_ref ? *st.bias_ref : !st.hold_biases.empty() ? median_per_axis(st.hold_biases) : bias;
    residuals(ref);
    std::vector<Vec3> near;
    for (std::size_t i = 0; i < sm.size(); ++i)
      if (r[i] <= 2 * thr) near.push_back(sm[i]);
    bias = near.empty() ? ref : median_per_axis(near);
    residuals(bias);
  } else {
    residuals(bias);
    std::vector<double> tmp = r;
    const double level = median_inplace(tmp);
    for (double& x : tmp) x = std::abs(x - level);
    thr = std::max(thr, level + st.o.gyro_sigma_factor * 1.4826 * median_inplace(tmp));
  }
  const std::size_t gap = static_cast<std::size_t>(std::lround(0.1 / std::max(st.dt_s, 1e-6)));
  std::vector<Core> out;
  std::size_t i = 0;
  while (i < r.size()) {
    if (r[i] > thr) {
      ++i;
      continue;
    }
    std::size_t j = i, last_ok = i;
    while (j + 1 < r.size() && (r[j + 1] <= thr || j + 1 - last_ok <= gap)) {
      ++j;
      if (r[j] <= thr) last_ok = j;
    }
    Core c = run;
    c.a = run.a + i, c.b = run.a + last_ok;
    if (i > 0) c.begin_cut = HoldEdge::kGyroMotion;
    if (last_ok + 1 < r.size()) c.end_cut = HoldEdge::kGyroMotion;
    c.gyro_bias = median_per_axis(std::vector<Vec3>(sm.begin() + static_cast<std::ptrdiff_t>(i),
                                                    sm.begin() + static_cast<std::ptrdiff_t>(last_ok + 1)));
    out.push_back(c);
    i = last_ok + 1;
  }
  return out;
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

void HoldTracker::State::reject(std::span<const Sample> accel, std::size_t x, std::size_t y, HoldRejection why,
                                std::string text) {
  det.rejected.push_back({accel[x].t_us, accel[y].t_us, why, std::move(text)});
  (why == HoldRejection::kShort ? det.rejected_short : why == HoldRejection::kRotating ? det.rejected_drift
                                                                                      : det.rejected_gyro)++;
}

namespace {

// A still core split where the block means leave the segment's first block by more than the
// allowance (a low-variance run may hold a pose, then turn slowly, then hold another); each
// piece trimmed by the accelerometer, then kept if long enough and not rotating.
void split_core(HoldTracker::State& st, std::span<const Sample> accel, const Core& core, std::size_t run_a,
                std::size_t run_b, bool record, std::vector<StaticInterval>* out) {
  const std::size_t block = std::max<std::size_t>(8, st.w / 4);
  const double half_range = st.reading_scale(accel[(core.a + core.b) / 2].value);
  const double sin_drift = std::sin(st.o.max_drift_deg * M_PI / 180.0);
  const double noise_floor = st.det.noise_floor;
  const double allowed = std::max(6.0 * std::sqrt(2.0 * noise_floor / static_cast<double>(block)), half_range * sin_drift);
  auto emit = [&](std::size_t x0, std::size_t y0, HoldEdge begin_cut0, HoldEdge end_cut0) {
    Core piece{x0, y0, begin_cut0, end_cut0, std::nullopt};
    detail::trim_by_accel(st, accel, &piece);
    const std::size_t x = piece.a, y = piece.b;
    const double dur_s = static_cast<double>(accel[y].t_us - accel[x].t_us) * 1e-6;
    if (dur_s < st.o.min_hold_s || y - x + 1 < 8) {
      if (record) st.reject(accel, x, y, HoldRejection::kShort, fmt::format("still for {:.2f} s (at least {:.2f} s)", dur_s, st.o.min_hold_s));
      return;
    }
    const std::size_t qn = std::max<std::size_t>(1, (y - x + 1) / 4);
    const double drift = (mean_of(accel, y - qn + 1, y) - mean_of(accel, x, x + qn - 1)).norm();
    const double noise = std::sqrt(2.0 * noise_floor / static_cast<double>(qn));
    if (drift > std::max(6.0 * noise, half_range * sin_drift)) {
      if (record) st.reject(accel, x, y, HoldRejection::kRotating, "the reading rotated during the hold (a slow turn)");
      return;
    }
    out->push_back({x, y, accel[x].t_us, accel[y].t_us, accel[run_a].t_us, accel[run_b].t_us, piece.begin_cut, piece.end_cut});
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
}

}  // namespace

std::vector<StaticInterval> HoldTracker::State::judge(std::span<const Sample> accel, std::span<const Sample> gyro,
                                                      std::size_t a, std::size_t b, bool open_end, bool record) {
  std::vector<StaticInterval> out;
  const Core run{a, b, a == 0 ? HoldEdge::kRecordingEdge : HoldEdge::kAccelMotion,
                 open_end || b + 1 >= accel.size() ? HoldEdge::kRecordingEdge : HoldEdge::kAccelMotion, std::nullopt};
  const std::vector<Core> cores = detail::cores_by_gyro(*this, accel, gyro, run);
  if (cores.empty() && record) reject(accel, a, b, HoldRejection::kShort, "the gyro saw motion throughout");
  // The other holds' bias (a plain vector: gcc sees optional<Vec3> as maybe-uninitialized).
  const bool have_ref = bias_ref.has_value() || !hold_biases.empty();
  const Vec3 ref = bias_ref ? *bias_ref : have_ref ? detail::median_per_axis(hold_biases) : Vec3::Zero();
  const double turn_limit = have_ref && ref.norm() < 5 ? o.gyro_still_dps * M_PI / 180
                                                       : o.gyro_turn_factor * det.gyro_noise_threshold;
  for (const Core& core : cores) {
    const double off = core.gyro_bias && have_ref ? (*core.gyro_bias - ref).norm() : 0.0;
    if (off > turn_limit) {
      if (record)
        reject(accel, core.a, core.b, HoldRejection::kTurning,
               fmt::format("turning: the gyro's mean rate differs from the other holds' by {:.3g} (limit {:.3g})",
                           off, turn_limit));
      continue;
    }
    const std::size_t before = out.size();
    split_core(*this, accel, core, a, b, record, &out);
    if (record && core.gyro_bias && out.size() > before) hold_biases.push_back(*core.gyro_bias);
  }
  if (record)
    for (const StaticInterval& iv : out) det.intervals.push_back(iv);
  return out;
}

}  // namespace imucal

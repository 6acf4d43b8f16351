// Hold detection over a whole recording (detect_static) and incrementally (HoldTracker): one
// scan of the variance windows, the same judgement of each run.
#include "imucal/static_detector.hpp"

#include <algorithm>
#include <cmath>

#include "detail/hold_state.hpp"
#include "detail/robust_stats.hpp"

namespace imucal {

bool StaticOptions::is_valid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(window_s > 0 && window_s < 1e6)) return fail("window_s must be positive");
  if (!(min_hold_s >= 0 && min_hold_s < 1e6)) return fail("min_hold_s must not be negative");
  if (!(variance_factor > 1 && variance_factor < 1e12)) return fail("variance_factor must exceed 1");
  if (!(max_drift_deg > 0 && max_drift_deg < 90)) return fail("max_drift_deg must be in (0, 90)");
  if (!(gyro_sigma_factor > 0 && gyro_sigma_factor < 1e6)) return fail("gyro_sigma_factor must be positive");
  if (!(gyro_smooth_s > 0 && gyro_smooth_s < 1e3)) return fail("gyro_smooth_s must be positive");
  if (!(gyro_still_dps > 0 && gyro_still_dps < 1e4)) return fail("gyro_still_dps must be positive");
  if (!(gyro_turn_factor > 0 && gyro_turn_factor < 1e6)) return fail("gyro_turn_factor must be positive");
  return true;
}

std::string_view to_string(HoldEdge e) {
  switch (e) {
    case HoldEdge::kAccelMotion: return "accelerometer moving";
    case HoldEdge::kGyroMotion: return "gyro turning";
    case HoldEdge::kAccelShift: return "accelerometer shifted";
    case HoldEdge::kRotation: return "reading rotated";
    case HoldEdge::kRecordingEdge: return "end of data";
  }
  return "?";
}

std::string_view to_string(HoldRejection r) {
  switch (r) {
    case HoldRejection::kShort: return "short";
    case HoldRejection::kRotating: return "rotating";
    case HoldRejection::kTurning: return "turning";
  }
  return "?";
}

// Still centres in [scan, end) extend or close runs; closed runs go to `closed` as sample
// ranges. The range of still readings feeds the drift allowance.
void HoldTracker::State::scan_centres(std::span<const Sample> accel, std::span<const Sample> gyro, bool final_call) {
  std::vector<std::pair<std::size_t, std::size_t>> closed;
  const std::size_t tail = w - 1 - h;  // samples a window reaches past its centre
  auto close = [&](std::size_t c1, std::size_t c2) { closed.emplace_back(c1 - h, std::min(accel.size() - 1, c2 + tail)); };
  for (std::size_t c = std::max(scan, h); c < var.size(); ++c) {
    const bool still = static_cast<double>(var[c]) < det.threshold;
    if (still) {
      lo = lo.cwiseMin(accel[c].value);
      hi = hi.cwiseMax(accel[c].value);
      if (!run_first) run_first = c;
    } else if (run_first) {
      close(*run_first, c - 1);
      run_first.reset();
    }
  }
  scan = var.size();
  if (final_call && run_first && scan > 0) {
    close(*run_first, scan - 1);
    run_first.reset();
  }
  if (fixed_floors && !bias_ref) {
    // The gyro bias of the whole recording, as live: the median of the holds' own biases, from
    // a first judgement without it (runs may hold motion, so their plain medians would not do).
    for (const auto& [a, b] : closed) judge(accel, gyro, a, b, false, true);
    if (!hold_biases.empty()) bias_ref = detail::median_per_axis(hold_biases);
    const double noise_floor = det.noise_floor, threshold = det.threshold, gyro_threshold = det.gyro_noise_threshold;
    const std::size_t window = det.window_samples;
    det = StaticDetection{};
    det.noise_floor = noise_floor, det.threshold = threshold, det.gyro_noise_threshold = gyro_threshold;
    det.window_samples = window;
    hold_biases.clear();
  }
  for (const auto& [a, b] : closed) judge(accel, gyro, a, b, false, true);
  open.reset();
  if (run_first) {
    const std::size_t a = *run_first - h, b = std::min(accel.size() - 1, scan - 1 + tail);
    const auto now = judge(accel, gyro, a, b, true, false);
    if (!now.empty() && now.back().end_cut == HoldEdge::kRecordingEdge) open = now.back();
  }
}

HoldTracker::HoldTracker(StaticOptions options) : s_(std::make_unique<State>()) { s_->o = options; }
HoldTracker::~HoldTracker() = default;
HoldTracker::HoldTracker(HoldTracker&&) noexcept = default;
HoldTracker& HoldTracker::operator=(HoldTracker&&) noexcept = default;

void HoldTracker::update(std::span<const Sample> accel, std::span<const Sample> gyro) {
  State& s = *s_;
  if (s.w == 0) {
    if (accel.size() < 20) return;
    s.start(accel, gyro);
  }
  if (s.wg == 0 && gyro.size() >= 20 && !s.fixed_floors) s.start_gyro(gyro);
  s.extend(accel, gyro);
  if (!s.fixed_floors) s.refresh_floors();
  s.scan_centres(accel, gyro, false);
}

void HoldTracker::finish(std::span<const Sample> accel, std::span<const Sample> gyro) {
  State& s = *s_;
  if (s.w == 0) {
    if (accel.size() < 5) return;
    s.start(accel, gyro);
  }
  s.extend(accel, gyro);
  if (!s.fixed_floors) s.refresh_floors();
  s.scan_centres(accel, gyro, true);
}

const StaticDetection& HoldTracker::detection() const { return s_->det; }
const std::optional<StaticInterval>& HoldTracker::open_hold() const { return s_->open; }

StaticDetection detect_static(std::span<const Sample> accel, std::span<const Sample> gyro, const StaticOptions& options) {
  if (accel.size() < 5) return {};
  HoldTracker t(options);
  HoldTracker::State& s = *t.s_;
  s.fixed_floors = true;
  s.start(accel, gyro);
  s.extend(accel, gyro);
  s.refresh_floors();
  s.scan_centres(accel, gyro, true);
  return s.det;
}

}  // namespace imucal

// The hold detector's building blocks: sliding window variance, the histogram noise floor and
// the gyro's box means.
#include <algorithm>

#include "detail/hold_state.hpp"

namespace imucal::detail {

void SlidingVariance::refresh(std::span<const Sample> s) {
  ref_ = s[lo_].value;
  sum_.setZero();
  sq_.setZero();
  for (std::size_t q = lo_; q < lo_ + w_; ++q) {
    const Vec3 d = s[q].value - ref_;
    sum_ += d;
    sq_ += d.cwiseProduct(d);
  }
  since_refresh_ = 0;
  primed_ = true;
}

std::optional<double> SlidingVariance::next(std::span<const Sample> s) {
  if (w_ < 2 || lo_ + w_ > s.size()) return std::nullopt;
  if (!primed_ || since_refresh_ >= 4096) {
    refresh(s);
  } else {
    const Vec3 d_out = s[lo_ - 1].value - ref_, d_in = s[lo_ + w_ - 1].value - ref_;
    sum_ += d_in - d_out;
    sq_ += d_in.cwiseProduct(d_in) - d_out.cwiseProduct(d_out);
  }
  const double inv_w = 1.0 / static_cast<double>(w_);
  const Vec3 m = sum_ * inv_w;
  const Vec3 v = (sq_ * inv_w - m.cwiseProduct(m)).cwiseMax(0.0);
  ++lo_;
  ++since_refresh_;
  return v.sum() * static_cast<double>(w_) / static_cast<double>(w_ - 1);
}

void FloorHistogram::add(double v) {
  if (!std::isfinite(v)) return;
  ++n_;
  if (v <= 0) {
    ++zeros_;
    return;
  }
  const int b = static_cast<int>(std::floor((std::log2(v) + 100.0) * 64.0));
  ++bins_[static_cast<std::size_t>(std::clamp(b, 0, kBins - 1))];
}

double FloorHistogram::floor(std::size_t cap) const {
  if (n_ == 0) return INFINITY;
  // Still time can be a tiny part of a long recording (10 holds in hours of tumble), so a
  // plain percentile would land in the motion: the k-th smallest, k ≤ cap.
  const std::size_t k = std::min(n_ - 1, std::min(n_ / 20, cap)) + 1;
  if (zeros_ >= k) return 0;
  std::size_t seen = zeros_;
  for (int b = 0; b < kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= k) return std::exp2((b + 0.5) / 64.0 - 100.0);
  }
  return INFINITY;
}

void GyroMeans::extend(std::span<const Sample> gyro) {
  if (gyro.empty()) return;
  if (prefix_.empty()) {
    ref_ = gyro[0].value;
    prefix_.push_back(Vec3::Zero());
  }
  for (std::size_t k = prefix_.size() - 1; k < gyro.size(); ++k) prefix_.push_back(prefix_.back() + (gyro[k].value - ref_));
}

std::optional<Vec3> GyroMeans::mean(std::span<const Sample> gyro, std::int64_t t0, std::int64_t t1) const {
  const std::size_t n = std::min(gyro.size(), prefix_.size() - 1);
  const auto first = gyro.begin(), last = gyro.begin() + static_cast<std::ptrdiff_t>(n);
  const auto lo = std::lower_bound(first, last, t0, [](const Sample& s, std::int64_t t) { return s.t_us < t; });
  const auto hi = std::upper_bound(lo, last, t1, [](std::int64_t t, const Sample& s) { return t < s.t_us; });
  if (hi == lo) return std::nullopt;
  const std::size_t a = static_cast<std::size_t>(lo - first), b = static_cast<std::size_t>(hi - first);
  return Vec3((prefix_[b] - prefix_[a]) / static_cast<double>(b - a) + ref_);
}

std::vector<Vec3> GyroMeans::means_at(std::span<const Sample> gyro, std::span<const Sample> at,
                                      std::int64_t half_us) const {
  std::vector<Vec3> out(at.size(), Vec3::Constant(NAN));
  const std::size_t n = std::min(gyro.size(), prefix_.size() - 1);
  if (at.empty() || n == 0) return out;
  const auto first = gyro.begin(), last = gyro.begin() + static_cast<std::ptrdiff_t>(n);
  std::size_t lo = static_cast<std::size_t>(
      std::lower_bound(first, last, at[0].t_us - half_us, [](const Sample& s, std::int64_t t) { return s.t_us < t; }) - first);
  std::size_t hi = lo;
  for (std::size_t i = 0; i < at.size(); ++i) {
    while (lo < n && gyro[lo].t_us < at[i].t_us - half_us) ++lo;
    if (hi < lo) hi = lo;
    while (hi < n && gyro[hi].t_us <= at[i].t_us + half_us) ++hi;
    if (hi > lo) out[i] = (prefix_[hi] - prefix_[lo]) / static_cast<double>(hi - lo) + ref_;
  }
  return out;
}

}  // namespace imucal::detail

// The hold detector's building blocks: sliding window variance, the histogram noise floor and
// the gyro's box means.
#include <algorithm>
#include <cstring>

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

namespace {

// The bin of a positive finite double: its binary exponent and the top 6 bits of its mantissa
// (64 bins per octave, linear within it), straight from the bits (no log per value).
constexpr int kSubBits = 6;
int bin_of(double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  const int exponent = static_cast<int>((bits >> 52) & 0x7FF) - 1023;
  const int sub = static_cast<int>((bits >> (52 - kSubBits)) & ((1u << kSubBits) - 1));
  return (exponent + 100) * (1 << kSubBits) + sub;
}

double value_of(int bin) {
  const int exponent = bin / (1 << kSubBits) - 100, sub = bin % (1 << kSubBits);
  return std::ldexp(1.0 + (sub + 0.5) / (1 << kSubBits), exponent);
}

}  // namespace

void FloorHistogram::add(double v) {
  if (!std::isfinite(v)) return;
  ++n_;
  if (v <= 0) {
    ++zeros_;
    return;
  }
  ++bins_[static_cast<std::size_t>(std::clamp(bin_of(v), 0, kBins - 1))];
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
    if (seen >= k) return value_of(b);
  }
  return INFINITY;
}

void GyroMeans::extend(std::span<const Sample> gyro) {
  if (gyro.empty()) return;
  if (count_ == 0) ref_ = gyro[0].value;
  count_ = gyro.size();
}

namespace {

// Centred box means of length len (samples) over v.
std::vector<Vec3> box(const std::vector<Vec3>& v, std::size_t len) {
  std::vector<Vec3> prefix(v.size() + 1, Vec3::Zero()), out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) prefix[i + 1] = prefix[i] + v[i];
  const std::size_t lo_half = len / 2, hi_half = len - 1 - lo_half;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::size_t a = i >= lo_half ? i - lo_half : 0, b = std::min(v.size() - 1, i + hi_half);
    out[i] = (prefix[b + 1] - prefix[a]) / static_cast<double>(b - a + 1);
  }
  return out;
}

}  // namespace

std::vector<Vec3> GyroMeans::means_at(std::span<const Sample> gyro, std::span<const Sample> at, double box_s) const {
  std::vector<Vec3> out(at.size(), Vec3::Constant(NAN));
  const std::size_t n = std::min(gyro.size(), count_);
  if (at.empty() || n < 2) return out;
  // Three cascaded boxes of box_s, 0.8 box_s and 2/3 box_s: nulls at 1/box_s and 1.25 and 1.5
  // times that (8, 10 and 12 Hz for 0.125 s), so hand tremor is gone, and the slow sway stays.
  const double gdt = static_cast<double>(gyro[n - 1].t_us - gyro[0].t_us) * 1e-6 / static_cast<double>(n - 1);
  const std::size_t l1 = std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(box_s / std::max(gdt, 1e-6))));
  const std::size_t l2 = std::max<std::size_t>(1, l1 * 4 / 5), l3 = std::max<std::size_t>(1, l1 * 2 / 3);
  const auto reach = static_cast<std::int64_t>(1.5 * box_s * 1e6);
  auto by_time = [](const Sample& s, std::int64_t t) { return s.t_us < t; };
  const auto first = gyro.begin(), last = gyro.begin() + static_cast<std::ptrdiff_t>(n);
  const std::size_t g0 = static_cast<std::size_t>(std::lower_bound(first, last, at.front().t_us - reach, by_time) - first);
  const std::size_t g1 = static_cast<std::size_t>(std::lower_bound(first, last, at.back().t_us + reach + 1, by_time) - first);
  if (g1 <= g0) return out;
  std::vector<Vec3> v(g1 - g0);
  for (std::size_t k = g0; k < g1; ++k) v[k - g0] = gyro[k].value - ref_;  // shifted: raw counts keep precision
  const std::vector<Vec3> sm = box(box(box(v, l1), l2), l3);
  // A box that spans a gap in the data (lost samples) mixes what came before and after it:
  // no value there (the hold detector counts it as not still).
  const auto span_us = static_cast<std::int64_t>(1.5 * static_cast<double>(l1 + l2 + l3) * gdt * 1e6);
  std::size_t k = g0;
  for (std::size_t i = 0; i < at.size(); ++i) {
    while (k + 1 < g1 && std::llabs(gyro[k + 1].t_us - at[i].t_us) <= std::llabs(gyro[k].t_us - at[i].t_us)) ++k;
    if (std::llabs(gyro[k].t_us - at[i].t_us) > reach) continue;
    const std::size_t a = k >= g0 + (l1 + l2 + l3) / 2 ? k - (l1 + l2 + l3) / 2 : g0;
    const std::size_t b = std::min(g1 - 1, k + (l1 + l2 + l3) / 2);
    if (gyro[b].t_us - gyro[a].t_us <= span_us) out[i] = sm[k - g0] + ref_;
  }
  return out;
}

}  // namespace imucal::detail

#pragma once
// Small robust statistics: medians without sorting everything.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "imucal/types.hpp"

namespace imucal::detail {

/// The stride that spreads at most about `max` picks evenly over `n` items (i = 0, s, 2s, ...):
/// what the plots, the unit detection and the live fit subsample with.
constexpr std::size_t subsample_stride(std::size_t n, std::size_t max) { return n / max + 1; }

/// The q-quantile of v by rank (element floor(q·n) of the sorted values, the last for q >= 1);
/// NaN for none. Reorders v.
inline double percentile_inplace(std::vector<double>& v, double q) {
  if (v.empty()) return NAN;
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(rank));
  auto at = v.begin() + static_cast<std::ptrdiff_t>(k);
  std::nth_element(v.begin(), at, v.end());
  return *at;
}

/// The median of v (the upper one for an even count); NaN for none. Reorders v.
inline double median_inplace(std::vector<double>& v) { return percentile_inplace(v, 0.5); }

/// Per-axis median of vectors; entries with a NaN are skipped.
inline Vec3 median_per_axis(const std::vector<Vec3>& v) {
  Vec3 m = Vec3::Constant(NAN);
  std::vector<double> axis;
  axis.reserve(v.size());
  for (int a = 0; a < 3; ++a) {
    axis.clear();
    for (const Vec3& x : v)
      if (x.allFinite()) axis.push_back(x(a));
    m(a) = median_inplace(axis);
  }
  return m;
}

}  // namespace imucal::detail

#pragma once
// Small robust statistics: medians without sorting everything.
#include <algorithm>
#include <cmath>
#include <vector>

#include "imucal/types.hpp"

namespace imucal::detail {

/// The median of v (the upper one for an even count); NaN for none. Reorders v.
inline double median_inplace(std::vector<double>& v) {
  if (v.empty()) return NAN;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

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

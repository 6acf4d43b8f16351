#pragma once
// Conversions of decoded numbers that may be anything (NaN, huge) in a damaged file: a plain
// static_cast of such a double to an integer is undefined behaviour.
#include <cmath>
#include <cstdint>
#include <limits>

namespace imucal::plugin {

template <class I>
I saturate(double v) {
  if (!(v == v)) return 0;
  constexpr double lo = static_cast<double>(std::numeric_limits<I>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<I>::max());
  if (v <= lo) return std::numeric_limits<I>::min();
  if (v >= hi) return std::numeric_limits<I>::max();
  return static_cast<I>(v);
}

}  // namespace imucal::plugin

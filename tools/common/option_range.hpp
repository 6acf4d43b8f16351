#pragma once
// Range checks of numeric command-line options, shared by imucal-batch and imucal-tui: a
// value out of range (or NaN, which fails every comparison) is a usage error naming it.

#include <cmath>
#include <fmt/format.h>
#include <string>
#include <vector>

namespace imucal::cli {

struct OptionRange {
  const char* option;
  double value;
  double lo, hi;
  bool lo_open = false;  ///< value must exceed lo (else: at least lo)
  bool given = true;     ///< only checked when the option was given
  const char* note = "";
};

/// The first option out of its range, as "--hold-s -1 is out of range: must be > 0 and <= 3600", or "".
inline std::string first_out_of_range(const std::vector<OptionRange>& ranges) {
  for (const OptionRange& r : ranges) {
    if (!r.given) continue;
    const bool ok = std::isfinite(r.value) && (r.lo_open ? r.value > r.lo : r.value >= r.lo) && r.value <= r.hi;
    if (!ok)
      return fmt::format("{} {} is out of range: must be {} {} and <= {}{}", r.option, r.value, r.lo_open ? ">" : ">=", r.lo, r.hi,
                         r.note);
  }
  return {};
}

}  // namespace imucal::cli

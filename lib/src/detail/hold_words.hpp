#pragma once
// What the live session says of a hold refused as too short.

#include <fmt/format.h>

#include <cmath>
#include <string>

namespace imucal::detail {

/// "hold too short: still for 1.4 s of 1.5 s; hold each pose longer": the time held rounded down
/// (rounded to nearest, a 1.46 s hold read "1.5 s of 1.5 s"), the time needed as given.
inline std::string short_hold_event(double held_s, double hold_s) {
  return fmt::format("hold too short: still for {:.1f} s of {:g} s; hold each pose longer", std::floor(held_s * 10) / 10, hold_s);
}

}  // namespace imucal::detail

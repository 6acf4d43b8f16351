#pragma once
// PX4 and ArduPilot fill the int16 fields of SCALED_IMU*/RAW_IMU with a C cast, which truncates
// toward zero (docs/readers.md, the tlog row): a reading n stands for (n, n+1) when n > 0 and for
// (n−1, n) when n < 0. Taking the interval's midpoint removes the half-LSB bias that would
// otherwise move every averaged offset; 0 stands for (−1, 1), whose midpoint is 0.

#include <cstdint>

namespace imucal::plugin {

inline double untruncate(std::int16_t v) { return v > 0 ? v + 0.5 : v < 0 ? v - 0.5 : 0.0; }

}  // namespace imucal::plugin

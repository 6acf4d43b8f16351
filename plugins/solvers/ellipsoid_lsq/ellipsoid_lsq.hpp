#pragma once
/// @file ellipsoid_lsq.hpp
/// Solver `ellipsoid_lsq`: closed-form algebraic ellipsoid fit (one pass, no iteration),
/// projected onto the model (axis-aligned family for models of ≤ 6 parameters). It is also
/// the initial guess of the iterative solvers on magnetometer data. Its estimate is biased
/// at low SNR; the reported σ are the geometric ones at its solution.
namespace imucal {
class Registry;
void register_ellipsoid_lsq(Registry& registry);
}  // namespace imucal

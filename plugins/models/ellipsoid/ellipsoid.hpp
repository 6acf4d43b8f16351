#pragma once
/// @file ellipsoid.hpp
/// Model `ellipsoid`: hard iron + soft iron for magnetometers, symmetric M.
///
/// \f$ c = (I + E)(r + b) \f$ with E = [[e_xx, e_xy, e_xz], [e_xy, e_yy, e_yz],
/// [e_xz, e_yz, e_zz]] (symmetric).
/// Parameter order: e_xx, e_yy, e_zz, e_xy, e_xz, e_yz, b_x, b_y, b_z.
/// I + E must be positive definite. Observable: all 9 (MᵀM and b determine a symmetric
/// positive definite M uniquely); a rotation of the sensor frame is not observable and the
/// symmetric choice is exactly what PX4 (CAL_MAGn_*ODIAG) and ArduPilot (COMPASS_ODI*) store.
namespace imucal {
class Registry;
void register_ellipsoid(Registry& registry);
}  // namespace imucal

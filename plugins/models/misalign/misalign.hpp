#pragma once
/// @file misalign.hpp
/// Model `misalign`: the course's full model T·K·(r + b), parameterised by what a magnitude
/// cost can see.
///
/// \f$ c = T K (r + b) \f$ with T = [[1, t_xy, t_xz], [0, 1, t_yz], [0, 0, 1]] and
/// \f$ K = \mathrm{diag}(1+s_x, 1+s_y, 1+s_z) \f$.
/// Parameter order: t_xy, t_xz, t_yz, s_x, s_y, s_z, b_x, b_y, b_z.
///
/// Observability: |T K (r + b)| is unchanged by any rotation R applied on the left, so only
/// (TK)ᵀ(TK) and b are determined: 9 numbers. The unit upper-triangular T fixes the free
/// rotation by convention (calibrated x along the sensor's x axis, calibrated y in the
/// sensor's x–y plane); t_* are the non-orthogonality of the sensor axes (small angles, rad).
/// The rotation of the sensor triad relative to the body (the course's Δψ, Δθ, Δφ as a pure
/// rotation) is NOT observable from magnitudes and is never reported as estimated.
namespace imucal {
class Registry;
void register_misalign(Registry& registry);
}  // namespace imucal

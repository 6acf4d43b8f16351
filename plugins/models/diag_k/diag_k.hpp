#pragma once
/// @file diag_k.hpp
/// Model `diag_k`: per-axis scale and bias, the course's calFunc with T = I.
///
/// \f[ c = \mathrm{diag}(1+s_x,\,1+s_y,\,1+s_z)\,(r + b) \f]
/// Parameter order: s_x, s_y, s_z, b_x, b_y, b_z. The course's K = diag(1 + s).
/// Observable from a magnitude cost: all 6 (with ≥ 6 distinct orientations).
namespace imucal {
class Registry;
void register_diag_k(Registry& registry);
}  // namespace imucal

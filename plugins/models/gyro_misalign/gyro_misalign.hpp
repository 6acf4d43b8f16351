#pragma once
/// @file gyro_misalign.hpp
/// Model `gyro_misalign`: a gyroscope's bias, scale and full misalignment with the
/// accelerometer's frame as the reference (imu_tk's model), ω = T·K·(r + b).
///
/// T = [[1, t_xy, t_xz], [t_yx, 1, t_yz], [t_zx, t_zy, 1]] (each t: how much of one gyro axis
/// lies along another accelerometer axis, small angles, rad), K = diag(1+s_x, 1+s_y, 1+s_z).
/// Parameter order: t_xy, t_xz, t_yx, t_yz, t_zx, t_zy, s_x, s_y, s_z, b_x, b_y, b_z.
///
/// Observability: not from magnitudes (a gyro at rest reads only its bias). The bias comes from
/// the holds; T and K from rotations between holds (calibrate_gyro): a parameter is determined
/// only by rotations about the axes it acts on.
namespace imucal {
class Registry;
void register_gyro_misalign(Registry& registry);
}  // namespace imucal

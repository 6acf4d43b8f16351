#pragma once
// The explicit registration functions of the built-in plugins (no static initialisers).
namespace imucal {
class Registry;
void register_diag_k(Registry& registry);
void register_misalign(Registry& registry);
void register_ellipsoid(Registry& registry);
void register_gyro_misalign(Registry& registry);
void register_ceres_lm(Registry& registry);
void register_ellipsoid_lsq(Registry& registry);
void register_course_lm(Registry& registry);
void register_csv(Registry& registry);
void register_psp(Registry& registry);
void register_mat(Registry& registry);
void register_imutk_text(Registry& registry);
void register_tlog(Registry& registry);
void register_ulog(Registry& registry);
void register_dataflash(Registry& registry);
void register_json(Registry& registry);
void register_px4_params(Registry& registry);
void register_ardupilot_params(Registry& registry);
}  // namespace imucal

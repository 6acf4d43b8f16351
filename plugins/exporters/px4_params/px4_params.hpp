#pragma once
/// @file px4_params.hpp
/// Exporter `px4`: a QGroundControl-loadable .params file with CAL_ACCn_* and CAL_MAGn_*
/// (offsets, scales, off-diagonals) in PX4's convention: offset subtracted, sensor frame,
/// gauss. a = (raw − OFF) ⊙ SCALE; m = S·(raw − OFF), S symmetric from SCALE and ODIAG.
namespace imucal {
class Registry;
void register_px4_params(Registry& registry);
}  // namespace imucal

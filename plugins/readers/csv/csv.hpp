#pragma once
/// @file csv.hpp
/// Reader `csv`: comma-separated text with a header naming any of
/// `t,ax,ay,az,gx,gy,gz,mx,my,mz` (t in s; accel m/s²; gyro rad/s; mag gauss, or another unit
/// through ReaderOptions::mag_to_gauss). Other columns are ignored. A sensor whose three
/// fields are all empty in a row was not sampled in that row; a partly empty, NaN, Inf or
/// unparsable field drops that sensor's reading (reported). Rows whose time does not
/// increase are dropped (reported). Large inputs are parsed on several threads.
namespace imucal {
class Registry;
void register_csv(Registry& registry);
}  // namespace imucal

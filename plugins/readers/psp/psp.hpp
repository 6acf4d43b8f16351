#pragma once
/// @file psp.hpp
/// Reader `psp`: MATLAB Pixhawk Support Package "binary_logger" files, both layouts
/// (docs/readers.md): "MWLOGV01" (16-byte header, records without time) and
/// "MWLOG" (13-byte header, uint64 µs timestamp after every record). Channels are mapped by
/// ReaderOptions::channels (default as the course: ax,ay,az on 1–3, fx,fy,fz on 4–6 when
/// present; mx,my,mz for a 3-channel file read with sensor = mag). A feature-point channel
/// triple that is non-zero in a record is one feature point.
namespace imucal {
class Registry;
void register_psp(Registry& registry);
}  // namespace imucal

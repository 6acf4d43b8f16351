#pragma once
/// @file mat.hpp
/// Reader `mat`: MATLAB .mat files (v4, v5, v7.3) through matio. Reads one real 3×N or N×3
/// matrix: ReaderOptions::mat_variable, else the first of AccRaw, MagRaw, mag, acc, accel,
/// data, else the only such matrix. With no time base it is a list of accelerometer feature
/// points (one per pose, as the course's AccRaw.mat) or of magnetometer samples: the sensor
/// comes from ReaderOptions::sensor, else from the variable name (acc…/mag…).
namespace imucal {
class Registry;
void register_mat(Registry& registry);
}  // namespace imucal

#pragma once
/// @file projection.hpp
/// What the firmwares can store, and projecting a calibration onto it.
///
/// PX4 and ArduPilot keep per-axis accelerometer scales only, and a symmetric magnetometer
/// soft-iron matrix. An exporter refuses anything else unless asked to project; then the
/// error the projection introduces is reported.

#include <string>

#include "imucal/calibration.hpp"
#include "imucal/export.hpp"

namespace imucal {

struct Projection {
  Affine affine;            ///< what the firmware will apply (same units as the input)
  bool exact = true;        ///< nothing was dropped
  double angle_deg = 0;     ///< worst direction change over the sphere, degrees
  double magnitude_rel = 0; ///< worst relative magnitude change over the sphere
  std::string what;         ///< what was dropped, in words
};

/// Accelerometer: keep the diagonal of M (drops the cross-axis terms).
IMUCAL_EXPORT Projection project_diagonal(const Affine& a);
/// Magnetometer: the symmetric factor P of the polar decomposition M = U·P (drops the
/// rotation U, which a magnitude fit cannot observe anyway).
IMUCAL_EXPORT Projection project_symmetric(const Affine& a);

}  // namespace imucal

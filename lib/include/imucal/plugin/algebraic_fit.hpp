#pragma once
// Closed-form (algebraic) quadric fits: the ellipsoid_lsq solver and every initial guess.

#include <span>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/sensor_model.hpp"

namespace imucal::plugin {

enum class QuadricFamily {
  kSphere,       ///< centre + radius (4 unknowns)
  kAxisAligned,  ///< centre + 3 semi-axes along x, y, z (6)
  kGeneral,      ///< centre + symmetric shape (9)
};

/// Fits the family's quadric to `points` (total least squares on the algebraic distance,
/// after centring and scaling), and returns the affine map that sends it onto the sphere of
/// radius `target`: symmetric positive definite M, b = −centre. Errors when the fitted
/// quadric is not an ellipsoid or too few points are given. `threads` share the one pass over
/// the points (large inputs; the sums are added in a fixed order).
IMUCAL_EXPORT Expected<Affine> fit_quadric(std::span<const Vec3> points, QuadricFamily family, double target,
                                           unsigned threads = 1);

/// Minimum number of points the family needs.
IMUCAL_EXPORT int min_points(QuadricFamily family);

}  // namespace imucal::plugin

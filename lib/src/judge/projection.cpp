#include "imucal/projection.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <fmt/format.h>

namespace imucal {

namespace {

void measure(const Affine& from, Projection* p) {
  // Over calibrated directions of the original: how the projected map changes them.
  const double ga = M_PI * (3 - std::sqrt(5.0));
  const Mat3 Minv = from.M.inverse();
  for (int i = 0; i < 500; ++i) {
    const double z = 1 - (2 * i + 1.0) / 500, r = std::sqrt(1 - z * z);
    const Vec3 u(r * std::cos(ga * i), r * std::sin(ga * i), z);
    const Vec3 c2 = p->affine.M * (Minv * u);  // same raw, projected calibration
    const double ang = std::acos(std::clamp(c2.normalized().dot(u), -1.0, 1.0)) * 180 / M_PI;
    p->angle_deg = std::max(p->angle_deg, ang);
    p->magnitude_rel = std::max(p->magnitude_rel, std::abs(c2.norm() - 1));
  }
}

}  // namespace

Projection project_diagonal(const Affine& a) {
  Projection p;
  p.affine = a;
  p.affine.M = a.M.diagonal().asDiagonal();
  const double off = (a.M - p.affine.M).cwiseAbs().maxCoeff();
  p.exact = off <= 1e-12 * a.M.cwiseAbs().maxCoeff();
  if (!p.exact) {
    measure(a, &p);
    p.what = fmt::format("cross-axis terms up to {:.3g} dropped: directions change by up to {:.3f} deg, magnitudes by {:.3g} %",
                         off, p.angle_deg, 100 * p.magnitude_rel);
  }
  return p;
}

Projection project_symmetric(const Affine& a) {
  Projection p;
  p.affine = a;
  const double asym = (a.M - a.M.transpose()).cwiseAbs().maxCoeff();
  p.exact = asym <= 1e-12 * a.M.cwiseAbs().maxCoeff();
  if (p.exact) {
    p.affine.M = 0.5 * (a.M + a.M.transpose());
    return p;
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(a.M.transpose() * a.M);
  p.affine.M = es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  measure(a, &p);
  p.what = fmt::format("a rotation of {:.3f} deg dropped (polar decomposition); magnitudes unchanged, and a magnitude fit "
                       "cannot observe that rotation either way",
                       p.angle_deg);
  return p;
}

}  // namespace imucal

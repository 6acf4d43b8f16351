#include "imucal/plugin/algebraic_fit.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "detail/parallel.hpp"
#include "detail/robust_stats.hpp"

namespace imucal::plugin {

int min_points(QuadricFamily family) {
  switch (family) {
    case QuadricFamily::kSphere: return 4;
    case QuadricFamily::kAxisAligned: return 6;
    case QuadricFamily::kGeneral: return 9;
  }
  return 9;
}

namespace {

constexpr int kMaxTerms = 10;
using Row = Eigen::Matrix<double, kMaxTerms, 1>;

// Design row of one centred, scaled point for the family; returns the number of terms.
int design_row(const Vec3& u, QuadricFamily family, Row* row) {
  const double x = u.x(), y = u.y(), z = u.z();
  switch (family) {
    case QuadricFamily::kSphere:
      *row << x * x + y * y + z * z, 2 * x, 2 * y, 2 * z, 1, 0, 0, 0, 0, 0;
      return 5;
    case QuadricFamily::kAxisAligned:
      *row << x * x, y * y, z * z, 2 * x, 2 * y, 2 * z, 1, 0, 0, 0;
      return 7;
    case QuadricFamily::kGeneral:
      *row << x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z, 1;
      return 10;
  }
  return 0;
}

// Unpacks coefficients into x'Ax + 2g'x + c = 0.
void unpack(const Eigen::VectorXd& th, QuadricFamily family, Mat3* A, Vec3* g, double* c) {
  A->setZero();
  switch (family) {
    case QuadricFamily::kSphere:
      *A = Mat3::Identity() * th(0);
      *g << th(1), th(2), th(3);
      *c = th(4);
      break;
    case QuadricFamily::kAxisAligned:
      A->diagonal() << th(0), th(1), th(2);
      *g << th(3), th(4), th(5);
      *c = th(6);
      break;
    case QuadricFamily::kGeneral:
      *A << th(0), th(3), th(4), th(3), th(1), th(5), th(4), th(5), th(2);
      *g << th(6), th(7), th(8);
      *c = th(9);
      break;
  }
}

// Upper triangle of Σ row rowᵀ over points[lo, hi): plain arrays and a fixed term count per
// family, so that the compiler unrolls and vectorises the 55 products of the general family.
template <int kTerms>
void scatter_terms(const Vec3* pts, std::size_t lo, std::size_t hi, const Vec3& mean, double inv, QuadricFamily family,
                   double* up) {
  double acc[kTerms * (kTerms + 1) / 2] = {};
  Row row;
  for (std::size_t i = lo; i < hi; ++i) {
    design_row((pts[i] - mean) * inv, family, &row);
    int idx = 0;
    for (int r = 0; r < kTerms; ++r)
      for (int c = r; c < kTerms; ++c) acc[idx++] += row(r) * row(c);
  }
  for (int k = 0; k < kTerms * (kTerms + 1) / 2; ++k) up[k] = acc[k];
}

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void scatter(const Vec3* pts, std::size_t lo, std::size_t hi, const Vec3& mean, double inv, QuadricFamily family,
             double* up) {
  switch (family) {
    case QuadricFamily::kSphere: return scatter_terms<5>(pts, lo, hi, mean, inv, family, up);
    case QuadricFamily::kAxisAligned: return scatter_terms<7>(pts, lo, hi, mean, inv, family, up);
    case QuadricFamily::kGeneral: return scatter_terms<10>(pts, lo, hi, mean, inv, family, up);
  }
}

int terms_of(QuadricFamily family) {
  switch (family) {
    case QuadricFamily::kSphere: return 5;
    case QuadricFamily::kAxisAligned: return 7;
    case QuadricFamily::kGeneral: return 10;
  }
  return 10;
}

}  // namespace

Expected<Affine> fit_quadric(std::span<const Vec3> points, QuadricFamily family, double target, unsigned threads) {
  const int need = min_points(family);
  if (static_cast<int>(points.size()) < need) {
    return make_error(ErrorCode::kInsufficientData,
                      "algebraic fit needs at least " + std::to_string(need) + " points, got " +
                          std::to_string(points.size()));
  }
  // Centre and scale so that the design matrix is well conditioned whatever the units
  // (raw counts near 33000 as well as gauss); a strided subsample gives both well enough.
  const std::size_t stride = detail::subsample_stride(points.size(), 20000);
  Vec3 mean = Vec3::Zero();
  std::size_t ns = 0;
  for (std::size_t i = 0; i < points.size(); i += stride, ++ns) mean += points[i];
  mean /= static_cast<double>(ns);
  double ms = 0;
  for (std::size_t i = 0; i < points.size(); i += stride) ms += (points[i] - mean).squaredNorm();
  const double scale = std::sqrt(ms / static_cast<double>(ns));
  if (!(scale > 0) || !std::isfinite(scale)) {
    return make_error(ErrorCode::kInsufficientData, "all points are identical (a frozen sensor?)");
  }
  // Scatter matrix of the design rows: upper triangle, by hand (a 10×10 rank update per
  // point through Eigen's generic path costs several times more).
  const int n_terms = terms_of(family);
  const double inv = 1.0 / scale;
  const unsigned nt = std::max(1u, threads);
  std::vector<std::array<double, 55>> parts(nt);
  detail::parallel_chunks(points.size(), nt, [&](unsigned t, std::size_t lo, std::size_t hi) {
    parts[t].fill(0.0);
    scatter(points.data(), lo, hi, mean, inv, family, parts[t].data());
  });
  double up[55] = {};
  for (const auto& q : parts)
    for (int k = 0; k < 55; ++k) up[k] += q[k];
  Eigen::Matrix<double, kMaxTerms, kMaxTerms> S = Eigen::Matrix<double, kMaxTerms, kMaxTerms>::Zero();
  {
    int idx = 0;
    for (int r = 0; r < n_terms; ++r)
      for (int c = r; c < n_terms; ++c) S(c, r) = S(r, c) = up[idx++];
  }
  Eigen::MatrixXd Sn = S.topLeftCorner(n_terms, n_terms);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Sn);
  if (es.info() != Eigen::Success) {
    return make_error(ErrorCode::kNoConvergence, "algebraic fit: eigen decomposition failed");
  }
  Eigen::VectorXd th = es.eigenvectors().col(0);
  Mat3 A;
  Vec3 g;
  double c = 0;
  unpack(th, family, &A, &g, &c);
  if (A.trace() < 0) {
    A = -A, g = -g, c = -c;
  }
  Eigen::LDLT<Mat3> ldlt(A);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) {
    return make_error(ErrorCode::kInsufficientData,
                      "the points do not lie on an ellipsoid (too little of the sphere covered?)");
  }
  const Vec3 uc = -ldlt.solve(g);
  const double k = uc.dot(A * uc) - c;
  Eigen::SelfAdjointEigenSolver<Mat3> ea(A / k);
  if (!(k > 0) || ea.eigenvalues().minCoeff() <= 0) {
    return make_error(ErrorCode::kInsufficientData,
                      "the fitted quadric is not an ellipsoid (too little of the sphere covered?)");
  }
  // In original units: (x − xc)ᵀ Q (x − xc) = 1 with Q = A / (k s²); M = target · sqrt(Q).
  const Vec3 xc = mean + scale * uc;
  const Vec3 ev = ea.eigenvalues().cwiseSqrt() * (target / scale);
  Affine out;
  out.M = ea.eigenvectors() * ev.asDiagonal() * ea.eigenvectors().transpose();
  out.b = -xc;
  if (!out.M.allFinite() || !out.b.allFinite()) {
    return make_error(ErrorCode::kNoConvergence, "algebraic fit produced non-finite values");
  }
  return out;
}

}  // namespace imucal::plugin

#include "plugins/models/ellipsoid/ellipsoid.hpp"

#include <Eigen/Eigenvalues>
#include <memory>

#include "imucal/plugin/model_adapter.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

struct Ellipsoid {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    M << T(1.0) + p[0], p[3], p[4],
         p[3], T(1.0) + p[1], p[5],
         p[4], p[5], T(1.0) + p[2];
    b << p[6], p[7], p[8];
  }
};

class EllipsoidModel final : public plugin::ModelAdapter<Ellipsoid, 9> {
 public:
  std::string name() const override { return "ellipsoid"; }
  std::string equation() const override {
    return "c = (I + E) * (raw + b), E symmetric; params exx eyy ezz exy exz eyz bx by bz";
  }
  std::string observability() const override {
    return "all 9 parameters observable with full-sphere coverage; the symmetric soft-iron "
           "matrix is the unique positive definite choice, a sensor-frame rotation is not "
           "observable";
  }
  std::vector<std::string> param_names() const override {
    return {"exx", "eyy", "ezz", "exy", "exz", "eyz", "bx", "by", "bz"};
  }
  std::vector<double> from_affine(const Affine& a) const override {
    // Symmetric square root of MᵀM (polar decomposition's P): same magnitudes.
    Eigen::SelfAdjointEigenSolver<Mat3> es(a.M.transpose() * a.M);
    const Mat3 P = es.eigenvectors() * es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal() *
                   es.eigenvectors().transpose();
    return {P(0, 0) - 1, P(1, 1) - 1, P(2, 2) - 1, P(0, 1), P(0, 2), P(1, 2),
            a.b(0), a.b(1), a.b(2)};
  }
  std::vector<double> course_offset() const override { return {1, 1, 1, 0, 0, 0, 0, 0, 0}; }
  std::vector<std::vector<double>> test_instances() const override {
    return {{0, 0, 0, 0, 0, 0, 0, 0, 0},
            {0.05, -0.04, 0.02, 0.03, -0.02, 0.01, 0.12, -0.05, 0.2},
            {1.5, 1.2, 0.8, 0.1, -0.2, 0.05, -0.3, 0.4, 0.1}};
  }
  bool is_valid(const double* p, std::string* why) const override {
    if (!SensorModel::is_valid(p, why)) return false;
    Eigen::SelfAdjointEigenSolver<Mat3> es(affine(p).M);
    if (es.eigenvalues().minCoeff() <= 0) {
      if (why) *why = "soft-iron matrix is not positive definite";
      return false;
    }
    return true;
  }
};

}  // namespace

void register_ellipsoid(Registry& registry) { registry.add_model(std::make_unique<EllipsoidModel>()); }

}  // namespace imucal

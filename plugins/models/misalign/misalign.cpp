#include "plugins/models/misalign/misalign.hpp"

#include <Eigen/Cholesky>
#include <memory>

#include "imucal/plugin/model_adapter.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

struct Misalign {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    const T kx = T(1.0) + p[3], ky = T(1.0) + p[4], kz = T(1.0) + p[5];
    // T·K with T unit upper-triangular.
    M << kx, p[0] * ky, p[1] * kz,
         T(0.0), ky, p[2] * kz,
         T(0.0), T(0.0), kz;
    b << p[6], p[7], p[8];
  }
};

class MisalignModel final : public plugin::ModelAdapter<Misalign, 9> {
 public:
  std::string name() const override { return "misalign"; }
  std::string equation() const override {
    return "c = T * K * (raw + b), T = [[1,txy,txz],[0,1,tyz],[0,0,1]], K = diag(1+s); "
           "params txy txz tyz sx sy sz bx by bz";
  }
  std::string observability() const override {
    return "9 observable parameters: axis non-orthogonality (txy, txz, tyz), scales, biases; "
           "the rotation of the sensor triad relative to the body is not observable from "
           "magnitudes and is not estimated";
  }
  std::vector<std::string> param_names() const override {
    return {"txy", "txz", "tyz", "sx", "sy", "sz", "bx", "by", "bz"};
  }
  std::vector<double> from_affine(const Affine& a) const override {
    // Upper-triangular U with UᵀU = MᵀM (Cholesky of MᵀM, transposed): same magnitudes.
    const Mat3 G = a.M.transpose() * a.M;
    const Mat3 U = Eigen::LLT<Mat3>(G).matrixU();
    const Vec3 k = U.diagonal();
    return {U(0, 1) / k(1), U(0, 2) / k(2), U(1, 2) / k(2), k(0) - 1, k(1) - 1, k(2) - 1,
            a.b(0), a.b(1), a.b(2)};
  }
  std::vector<double> course_offset() const override { return {0, 0, 0, 1, 1, 1, 0, 0, 0}; }
  std::vector<std::vector<double>> test_instances() const override {
    return {{0, 0, 0, 0, 0, 0, 0, 0, 0},
            {0.01, -0.02, 0.015, 0.02, -0.03, 0.01, 0.2, -0.15, 0.3},
            {0.003, 0.001, -0.002, -0.9975, -0.9976, -0.9974, -33100, -33300, -32800}};
  }
};

}  // namespace

void register_misalign(Registry& registry) { registry.add_model(std::make_unique<MisalignModel>()); }

}  // namespace imucal

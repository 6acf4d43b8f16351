#include "plugins/models/gyro_misalign/gyro_misalign.hpp"

#include <memory>

#include "imucal/plugin/model_adapter.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

struct GyroMisalign {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    const T kx = T(1.0) + p[6], ky = T(1.0) + p[7], kz = T(1.0) + p[8];
    // T·K, T with unit diagonal: column j of M is k_j times column j of T.
    M << kx, p[0] * ky, p[1] * kz,
         p[2] * kx, ky, p[3] * kz,
         p[4] * kx, p[5] * ky, kz;
    b << p[9], p[10], p[11];
  }
};

class GyroMisalignModel final : public plugin::ModelAdapter<GyroMisalign, 12> {
 public:
  std::string name() const override { return "gyro_misalign"; }
  std::string equation() const override {
    return "w = T * K * (raw + b), T = [[1,txy,txz],[tyx,1,tyz],[tzx,tzy,1]], K = diag(1+s); "
           "params txy txz tyx tyz tzx tzy sx sy sz bx by bz";
  }
  std::string observability() const override {
    return "bias from the holds; scale and the six misalignment terms (gyro axes against the "
           "accelerometer's) from the rotations between holds: each needs rotation about the axes it acts on";
  }
  std::vector<std::string> param_names() const override {
    return {"txy", "txz", "tyx", "tyz", "tzx", "tzy", "sx", "sy", "sz", "bx", "by", "bz"};
  }
  std::vector<double> from_affine(const Affine& a) const override {
    // Exact: k_j = M_jj (T has a unit diagonal), T = M K⁻¹.
    const Vec3 k = a.M.diagonal();
    const Mat3 T = a.M * k.cwiseInverse().asDiagonal();
    return {T(0, 1), T(0, 2), T(1, 0), T(1, 2), T(2, 0), T(2, 1), k(0) - 1, k(1) - 1, k(2) - 1, a.b(0), a.b(1), a.b(2)};
  }
  std::vector<double> course_offset() const override { return {0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0}; }
  int min_orientations() const override { return 4; }
  bool magnitude_model() const override { return false; }
  std::vector<std::vector<double>> test_instances() const override {
    return {{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0},
            {0.01, -0.02, 0.015, 0.004, -0.006, 0.012, 0.02, -0.03, 0.01, 0.02, -0.015, 0.03},
            {0.003, 0.001, -0.002, 0.002, 0.001, -0.003, -0.99984, -0.99984, -0.99984, -32768, -32700, -32800}};
  }
};

}  // namespace

void register_gyro_misalign(Registry& registry) { registry.add_model(std::make_unique<GyroMisalignModel>()); }

}  // namespace imucal

#include "plugins/models/diag_k/diag_k.hpp"

#include <memory>

#include "imucal/plugin/model_adapter.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

struct DiagK {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    M.setZero();
    for (int i = 0; i < 3; ++i) {
      M(i, i) = T(1.0) + p[i];
      b(i) = p[3 + i];
    }
  }
};

class DiagKModel final : public plugin::ModelAdapter<DiagK, 6> {
 public:
  std::string name() const override { return "diag_k"; }
  std::string equation() const override {
    return "c = diag(1+sx, 1+sy, 1+sz) * (raw + b); params sx sy sz bx by bz";
  }
  std::string observability() const override {
    return "all 6 parameters are observable from magnitudes with >= 6 distinct orientations; "
           "cross-axis terms are not modelled";
  }
  std::vector<std::string> param_names() const override {
    return {"sx", "sy", "sz", "bx", "by", "bz"};
  }
  std::vector<double> from_affine(const Affine& a) const override {
    // Same magnitude behaviour along each axis: k_i = |column i of M|.
    std::vector<double> p(6);
    for (int i = 0; i < 3; ++i) {
      p[i] = a.M.col(i).norm() - 1.0;
      p[3 + i] = a.b(i);
    }
    return p;
  }
  std::vector<double> course_offset() const override { return {1, 1, 1, 0, 0, 0}; }
  std::vector<std::vector<double>> test_instances() const override {
    return {{0, 0, 0, 0, 0, 0},
            {0.02, -0.03, 0.01, 0.2, -0.15, 0.3},
            {-0.9975, -0.9976, -0.9974, -33100, -33300, -32800}};  // raw counts, as imu_tk's Xsens
  }
};

}  // namespace

void register_diag_k(Registry& registry) { registry.add_model(std::make_unique<DiagKModel>()); }

}  // namespace imucal

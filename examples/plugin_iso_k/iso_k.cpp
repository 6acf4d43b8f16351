// An out-of-tree model plugin: `iso_k`, one scale and three biases,
//   c = (1 + s)·(raw + b),   parameters s, bx, by, bz.
// Written like the built-in models: the equation once, Jacobians by plugin::ModelAdapter.
// Built against an installed imucal (CMakeLists.txt beside this file) and loaded with
// `imucal-batch --plugin libimucal_iso_k.so --mag-model iso_k ...`.
#include <imucal/plugin/model_adapter.hpp>
#include <imucal/plugin_abi.h>
#include <imucal/registry.hpp>

#include <memory>

namespace {

struct IsoK {
  template <class T>
  static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
    M = Eigen::Matrix<T, 3, 3>::Identity() * (T(1.0) + p[0]);
    b << p[1], p[2], p[3];
  }
};

class IsoKModel final : public imucal::plugin::ModelAdapter<IsoK, 4> {
 public:
  std::string name() const override { return "iso_k"; }
  std::string equation() const override { return "c = (1 + s) * (raw + b); params s bx by bz"; }
  std::string observability() const override { return "all 4 parameters observable with >= 4 distinct directions"; }
  std::vector<std::string> param_names() const override { return {"s", "bx", "by", "bz"}; }
  std::vector<double> from_affine(const imucal::Affine& a) const override {
    return {std::cbrt(std::abs(a.M.determinant())) - 1, a.b(0), a.b(1), a.b(2)};
  }
  std::vector<double> course_offset() const override { return {1, 0, 0, 0}; }
  std::vector<std::vector<double>> test_instances() const override { return {{0, 0, 0, 0}, {0.05, 0.1, -0.2, 0.3}}; }
};

}  // namespace

extern "C" __attribute__((visibility("default"))) uint32_t imucal_plugin_abi(void) {
#ifdef IMUCAL_EXAMPLE_WRONG_ABI
  return IMUCAL_PLUGIN_ABI_VERSION + 1000;  // for the test of the mismatch message
#else
  return IMUCAL_PLUGIN_ABI_VERSION;
#endif
}

extern "C" __attribute__((visibility("default"))) int imucal_plugin_register(imucal_registry* r, uint32_t abi) {
  if (abi != IMUCAL_PLUGIN_ABI_VERSION) return 1;
  reinterpret_cast<imucal::Registry*>(r)->add_model(std::make_unique<IsoKModel>());
  return 0;
}

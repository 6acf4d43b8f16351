#pragma once
/// @file plugin/model_adapter.hpp
/// Turns a small templated functor into a SensorModel with exact Jacobians (automatic
/// differentiation through plugin::Dual), so a model, built in or outside, is written once, as
/// its equation:
///
///     struct IsoK {
///       template <class T>
///       static void affine(const T* p, Eigen::Matrix<T, 3, 3>& M, Eigen::Matrix<T, 3, 1>& b) {
///         M = Eigen::Matrix<T, 3, 3>::Identity() * (T(1.0) + p[0]);
///         b << p[1], p[2], p[3];
///       }
///     };
///     class IsoKModel final : public imucal::plugin::ModelAdapter<IsoK, 4> { ... names ... };

#include "imucal/plugin/dual.hpp"
#include "imucal/sensor_model.hpp"

namespace imucal::plugin {

/// F provides `template <class T> static void affine(const T* p, Eigen::Matrix<T,3,3>& M,
/// Eigen::Matrix<T,3,1>& b)` for its N native parameters.
template <class F, int N>
class ModelAdapter : public SensorModel {
 public:
  int num_params() const override { return N; }

  Affine affine(const double* p) const override {
    Eigen::Matrix<double, 3, 3> M;
    Eigen::Matrix<double, 3, 1> b;
    F::affine(p, M, b);
    return Affine{M, b};
  }

  Affine affine_jacobian(const double* p, AffineJacobian* jac) const override {
    using D = Dual<N>;
    D pd[N];
    for (int k = 0; k < N; ++k) pd[k] = D(p[k], k);
    Eigen::Matrix<D, 3, 3> M;
    Eigen::Matrix<D, 3, 1> b;
    F::affine(pd, M, b);
    Affine a;
    jac->dM.assign(N, Mat3::Zero());
    jac->db.assign(N, Vec3::Zero());
    for (int r = 0; r < 3; ++r) {
      a.b(r) = b(r).a;
      for (int k = 0; k < N; ++k) jac->db[k](r) = b(r).v(k);
      for (int c = 0; c < 3; ++c) {
        a.M(r, c) = M(r, c).a;
        for (int k = 0; k < N; ++k) jac->dM[k](r, c) = M(r, c).v(k);
      }
    }
    return a;
  }
};

}  // namespace imucal::plugin

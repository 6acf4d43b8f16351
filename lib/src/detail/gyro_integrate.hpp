#pragma once
// The attitude change a gyro's readings imply: the quaternion q̇ = ½ q ⊗ (0, ω) integrated by
// RK4 with ω linear between samples; templated so Ceres can differentiate through it.

#include <Eigen/Core>
#include <vector>

namespace imucal::detail {

/// One transition's gyro readings: raw values and their times (s, from the first).
struct GyroSegment {
  std::vector<Eigen::Vector3d> raw;
  std::vector<double> t_s;
};

template <class T>
using Vec3T = Eigen::Matrix<T, 3, 1>;
template <class T>
using Vec4T = Eigen::Matrix<T, 4, 1>;  // quaternion w, x, y, z

template <class T>
Vec4T<T> quat_mul(const Vec4T<T>& a, const Vec4T<T>& b) {
  return Vec4T<T>(a(0) * b(0) - a(1) * b(1) - a(2) * b(2) - a(3) * b(3),
                  a(0) * b(1) + a(1) * b(0) + a(2) * b(3) - a(3) * b(2),
                  a(0) * b(2) - a(1) * b(3) + a(2) * b(0) + a(3) * b(1),
                  a(0) * b(3) + a(1) * b(2) - a(2) * b(1) + a(3) * b(0));
}

template <class T>
Vec4T<T> quat_rate(const Vec4T<T>& q, const Vec3T<T>& w) {
  return T(0.5) * quat_mul<T>(q, Vec4T<T>(T(0.0), w(0), w(1), w(2)));
}

/// The rotation from the segment's end frame to its start frame (body → start), as a
/// quaternion, for calibrated rates w_k = M (raw_k + b).
template <class T>
Vec4T<T> integrate_rk4(const GyroSegment& seg, const Eigen::Matrix<T, 3, 3>& M, const Eigen::Vector3d& b) {
  Vec4T<T> q(T(1.0), T(0.0), T(0.0), T(0.0));
  if (seg.raw.size() < 2) return q;
  Vec3T<T> w0 = M * (seg.raw[0] + b).template cast<T>();
  for (std::size_t k = 0; k + 1 < seg.raw.size(); ++k) {
    const Vec3T<T> w1 = M * (seg.raw[k + 1] + b).template cast<T>();
    const Vec3T<T> wm = T(0.5) * (w0 + w1);
    const T h(seg.t_s[k + 1] - seg.t_s[k]);
    const Vec4T<T> k1 = quat_rate<T>(q, w0);
    const Vec4T<T> k2 = quat_rate<T>(Vec4T<T>(q + T(0.5) * h * k1), wm);
    const Vec4T<T> k3 = quat_rate<T>(Vec4T<T>(q + T(0.5) * h * k2), wm);
    const Vec4T<T> k4 = quat_rate<T>(Vec4T<T>(q + h * k3), w1);
    q += h / T(6.0) * (k1 + T(2.0) * k2 + T(2.0) * k3 + k4);
    q /= q.norm();
    w0 = w1;
  }
  return q;
}

/// v expressed in the end frame, given v in the start frame and q (end → start): q⁻¹ v q.
template <class T>
Vec3T<T> rotate_back(const Vec4T<T>& q, const Vec3T<T>& v) {
  const Vec4T<T> qc(q(0), -q(1), -q(2), -q(3));
  const Vec4T<T> r = quat_mul<T>(quat_mul<T>(qc, Vec4T<T>(T(0.0), v(0), v(1), v(2))), q);
  return Vec3T<T>(r(1), r(2), r(3));
}

}  // namespace imucal::detail

// A host program built out of tree against an installed imucal: calibrates a synthetic
// magnetometer sphere with a known error and checks that it is recovered.
#include <imucal/imucal.hpp>

#include <cmath>
#include <cstdio>
#include <random>

int main() {
  const imucal::Registry reg = imucal::Registry::with_builtins();
  imucal::Affine truth;
  truth.M << 1.05, 0.02, 0.0, 0.02, 0.97, 0.01, 0.0, 0.01, 1.01;
  truth.b << 0.1, -0.05, 0.2;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 1);
  std::vector<imucal::Vec3> v;
  for (int i = 0; i < 4000; ++i) {
    const imucal::Vec3 u = imucal::Vec3(n(rng), n(rng), n(rng)).normalized();
    v.push_back(truth.M.inverse() * (0.5 * u) - truth.b + 0.001 * imucal::Vec3(n(rng), n(rng), n(rng)));
  }
  imucal::MagTaskOptions o;
  o.field_gauss = 0.5;
  auto r = imucal::calibrate_mag_vectors(reg, v, o);
  if (!r) {
    std::fprintf(stderr, "calibration failed: %s\n", r.error().message.c_str());
    return 1;
  }
  const double err = (r->calibration.affine.b - truth.b).norm();
  std::printf("imucal %s: offset error %.2e gauss\n", std::string(imucal::version()).c_str(), err);
  return err < 1e-3 ? 0 : 1;
}

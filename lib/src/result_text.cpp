#include <cstdio>
#include <sstream>

#include "imucal/calibrate.hpp"

namespace imucal {

namespace {
std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
}  // namespace

std::string SensorResult::brief() const {
  std::ostringstream os;
  const Calibration& c = calibration;
  os << "  " << to_string(c.sensor.kind) << c.sensor.instance << ": model " << c.model << ", solver "
     << c.solver << ", " << summary.iterations << " iterations, " << to_string(summary.termination)
     << "\n";
  os << "    target " << fmt("%.6g", target.value) << " " << target.unit << " (" << target.source << ")";
  if (c.normalized) os << ", mean norm " << fmt("%.6g", target.mean_norm) << " " << c.raw_unit;
  os << "\n    params";
  for (std::size_t k = 0; k < c.params.size(); ++k) {
    if (k % 3 == 0) os << "\n     ";
    char b[96];
    std::snprintf(b, sizeof b, " %4s = %12.6g ± %-10.3g", c.param_names[k].c_str(), c.params[k],
                  k < c.sigma.size() ? c.sigma[k] : 0.0);
    os << b;
  }
  os << "\n    M (calibrated = M·(raw + b))";
  for (int r = 0; r < 3; ++r) {
    char b[160];
    std::snprintf(b, sizeof b, "\n      [%13.7g %13.7g %13.7g]   b = %13.7g", c.affine.M(r, 0), c.affine.M(r, 1),
                  c.affine.M(r, 2), c.affine.b(r));
    os << b;
  }
  char b[256];
  std::snprintf(b, sizeof b, "\n    residual |c|-target: RMS %.4g → %.4g, max %.4g → %.4g %s over %zu %s",
                before.rms, after.rms, before.max, after.max, target.unit.c_str(), after.n,
                points.empty() ? "samples" : "feature points");
  os << b;
  if (autopilot) {
    std::snprintf(b, sizeof b, "\n    with the autopilot's calibration: RMS %.4g, max %.4g", autopilot->rms,
                  autopilot->max);
    os << b;
  }
  if (!points.empty()) {
    os << "\n    orientations: " << distinct_orientations << " distinct; course poses seen "
       << poses_covered.size() << "/10";
    for (const auto& p : poses_covered) os << " " << p;
  }
  os << "\n";
  return os.str();
}

}  // namespace imucal

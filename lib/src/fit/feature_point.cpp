#include "imucal/feature_point.hpp"

#include <algorithm>

namespace imucal {
namespace {

// A hand's slow sway moves the board by millimetres at 0.2–0.5 Hz; that acceleration does not
// average out over a hold of a few seconds, so σ/√n of white noise would understate the mean's
// error. The factor by which the variance of the mean along the reading (what the magnitude fit
// sees) exceeds the white estimate: from 16 block means (8 for short holds), their spread corrected for their
// lag-1 autocorrelation (n_eff = K (1 − ρ)/(1 + ρ), ρ ≤ 0.6); at least 1.
double slow_disturbance_factor(std::span<const Sample> s, std::size_t first, std::size_t last, const Vec3& mean,
                               double white_radial_var_of_mean) {
  const std::size_t n = last - first + 1;
  const std::size_t kBlocks = n >= 16 * 8 ? 16 : 8, len = n / kBlocks;
  if (len < 8 || !(white_radial_var_of_mean > 0)) return 1.0;
  const Vec3 u = mean.normalized();
  double m[16];
  for (std::size_t k = 0; k < kBlocks; ++k) {
    double sum = 0;
    for (std::size_t i = first + k * len; i < first + (k + 1) * len; ++i) sum += u.dot(s[i].value - mean);
    m[k] = sum / static_cast<double>(len);
  }
  double mu = 0, var = 0, cov1 = 0;
  for (std::size_t k = 0; k < kBlocks; ++k) mu += m[k] / static_cast<double>(kBlocks);
  for (std::size_t k = 0; k < kBlocks; ++k) var += (m[k] - mu) * (m[k] - mu);
  for (std::size_t k = 0; k + 1 < kBlocks; ++k) cov1 += (m[k] - mu) * (m[k + 1] - mu);
  if (!(var > 0)) return 1.0;
  const double rho = std::clamp(cov1 / var, 0.0, 0.6);
  const double var_of_mean = var / static_cast<double>((kBlocks - 1) * kBlocks) * (1 + rho) / (1 - rho);
  return std::max(1.0, var_of_mean / white_radial_var_of_mean);
}

}  // namespace

std::vector<FeaturePoint> make_feature_points(std::span<const Sample> samples,
                                              std::span<const StaticInterval> intervals) {
  std::vector<FeaturePoint> out;
  for (const StaticInterval& iv : intervals) {
    if (iv.last >= samples.size() || iv.first > iv.last) continue;
    FeaturePoint fp;
    fp.count = iv.last - iv.first + 1;
    const Vec3 ref = samples[iv.first].value;  // shift: raw counts would lose the variance
    Vec3 sum = Vec3::Zero();
    Mat3 sq = Mat3::Zero();
    for (std::size_t i = iv.first; i <= iv.last; ++i) {
      const Vec3 d = samples[i].value - ref;
      sum += d;
      sq += d * d.transpose();
    }
    const double n = static_cast<double>(fp.count);
    const Vec3 m = sum / n;
    fp.mean = ref + m;
    const Mat3 sample_cov = (sq - n * m * m.transpose()) / std::max(1.0, n - 1);
    fp.cov = sample_cov / n;
    const Vec3 u = fp.mean.normalized();
    fp.cov *= slow_disturbance_factor(samples, iv.first, iv.last, fp.mean, u.dot(fp.cov * u));
    fp.t_begin_us = iv.t_begin_us;
    fp.t_end_us = iv.t_end_us;
    out.push_back(fp);
  }
  return out;
}

std::vector<FeaturePoint> from_given(std::span<const GivenFeature> given) {
  std::vector<FeaturePoint> out;
  for (const GivenFeature& g : given) {
    FeaturePoint fp;
    fp.mean = g.mean;
    fp.t_begin_us = fp.t_end_us = g.t_us;
    out.push_back(fp);
  }
  return out;
}

}  // namespace imucal

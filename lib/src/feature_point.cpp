#include "imucal/feature_point.hpp"

namespace imucal {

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

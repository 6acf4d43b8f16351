#pragma once
// The hold detector's state, shared by detect_static (whole recording) and HoldTracker (live).

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <span>
#include <vector>

#include "imucal/static_detector.hpp"

namespace imucal::detail {

// Sliding variance (total over axes) of windows of w samples, extended one window at a time.
// Sums of (x − ref), ref refreshed every 4096 steps: raw counts near 33000 keep their variance.
class SlidingVariance {
 public:
  void reset(std::size_t w) { w_ = w, lo_ = 0, primed_ = false; }
  std::size_t window() const { return w_; }
  std::size_t next_start() const { return lo_; }
  /// The variance of the window starting at next_start(), or nothing if it does not fit.
  std::optional<double> next(std::span<const Sample> s);

 private:
  void refresh(std::span<const Sample> s);
  std::size_t w_ = 0, lo_ = 0, since_refresh_ = 0;
  bool primed_ = false;
  Vec3 ref_ = Vec3::Zero(), sum_ = Vec3::Zero(), sq_ = Vec3::Zero();
};

// The noise floor as the k-th smallest of the values seen (k = min(5 %, cap)), from a
// histogram of 64 bins per octave: constant memory, the same live and in batch.
class FloorHistogram {
 public:
  void add(double v);
  double floor(std::size_t cap) const;
  std::size_t count() const { return n_; }

 private:
  static constexpr int kBins = 64 * 200;  // 2^-100 .. 2^100, 64 per octave
  std::vector<std::uint32_t> bins_ = std::vector<std::uint32_t>(kBins, 0);
  std::size_t n_ = 0, zeros_ = 0;
};

// The gyro's low-passed values where the hold detector needs them.
class GyroMeans {
 public:
  void extend(std::span<const Sample> gyro);
  bool empty() const { return count_ < 2; }
  /// The gyro low-passed by three cascaded box means (the longest box_s), at the times of `at`
  /// (ascending); NaN where there is no gyro sample near.
  std::vector<Vec3> means_at(std::span<const Sample> gyro, std::span<const Sample> at, double box_s) const;

 private:
  std::size_t count_ = 0;
  Vec3 ref_ = Vec3::Zero();  // the first sample: raw counts keep their precision
};

}  // namespace imucal::detail

namespace imucal {

struct HoldTracker::State {
  StaticOptions o;
  bool fixed_floors = false;       // batch: floors and the bias reference set before the scan
  std::size_t w = 0, wg = 0, h = 0;
  double dt_s = 0;
  detail::SlidingVariance accel_var, gyro_var;
  detail::FloorHistogram accel_floor, gyro_floor;
  detail::GyroMeans gyro_means;
  std::vector<float> var;          // accel window variance by centre index (NaN: not yet)
  std::size_t scan = 0;            // next centre to scan
  std::optional<std::size_t> run_first;  // first still centre of the open run
  Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);  // still readings' range
  std::vector<Vec3> hold_biases;   // local gyro bias of each accepted hold
  std::optional<Vec3> bias_ref;    // batch: median over every run
  StaticDetection det;
  std::optional<StaticInterval> open;

  void start(std::span<const Sample> accel, std::span<const Sample> gyro);
  void start_gyro(std::span<const Sample> gyro);
  void extend(std::span<const Sample> accel, std::span<const Sample> gyro);
  void refresh_floors();
  void scan_centres(std::span<const Sample> accel, std::span<const Sample> gyro, bool final_call);
  // Judges the run of samples [a, b]; open = the run may go on (live). Returns the holds.
  void reject(std::span<const Sample> accel, std::size_t x, std::size_t y, HoldRejection why, std::string text);
  std::vector<StaticInterval> judge(std::span<const Sample> accel, std::span<const Sample> gyro, std::size_t a,
                                    std::size_t b, bool open_end, bool record);
  double reading_scale(const Vec3& reading) const;
};

}  // namespace imucal

#include "imucal/quality.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fmt/format.h>

#include "imucal/calibrate.hpp"
#include "imucal/registry.hpp"

#include "detail/numeric_jacobian.hpp"
#include "detail/parallel.hpp"
#include "detail/robust_stats.hpp"

namespace imucal {

namespace {

constexpr double kDeg = 180.0 / M_PI;
// MotionCal's band edges (degrees of latitude).
constexpr double kCapDeg = 78.52, kTropicDeg = 42.84;

// Cell layout: 0 north cap; 1..15 north temperate; 16..49 north tropical; 50..83 south
// tropical; 84..98 south temperate; 99 south cap. Longitude λ = atan2(y, x) + π.
struct Band {
  int first, count;
  double lat_lo, lat_hi;
};
constexpr Band kBands[] = {{0, 1, kCapDeg, 90},           {1, 15, kTropicDeg, kCapDeg},
                           {16, 34, 0, kTropicDeg},       {50, 34, -kTropicDeg, 0},
                           {84, 15, -kCapDeg, -kTropicDeg}, {99, 1, -90, -kCapDeg}};

Vec3 cell_centre(int cell) {
  for (const Band& b : kBands) {
    if (cell < b.first || cell >= b.first + b.count) continue;
    // Equal-area centre latitude: halfway in z.
    const double z = 0.5 * (std::sin(b.lat_lo / kDeg) + std::sin(b.lat_hi / kDeg));
    const double lon = (cell - b.first + 0.5) * 2 * M_PI / b.count - M_PI;
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return b.count == 1 ? Vec3(0, 0, b.lat_lo > 0 ? 1 : -1) : Vec3(r * std::cos(lon), r * std::sin(lon), z);
  }
  return Vec3::UnitZ();
}

struct Icosa {
  std::vector<Vec3> v;
  std::vector<std::array<int, 3>> faces;
  Icosa() {
    const double p = (1 + std::sqrt(5.0)) / 2;
    for (int s1 : {-1, 1})
      for (int s2 : {-1, 1}) {
        v.push_back(Vec3(0, s1, s2 * p).normalized());
        v.push_back(Vec3(s1, s2 * p, 0).normalized());
        v.push_back(Vec3(s2 * p, 0, s1).normalized());
      }
    const double edge = (v[0] - v[1]).norm();
    double e2 = 1e9;
    for (std::size_t i = 1; i < v.size(); ++i) e2 = std::min(e2, (v[0] - v[i]).norm());
    (void)edge;
    for (int a = 0; a < 12; ++a)
      for (int b = a + 1; b < 12; ++b)
        for (int c = b + 1; c < 12; ++c) {
          if (std::abs((v[a] - v[b]).norm() - e2) < 1e-9 && std::abs((v[b] - v[c]).norm() - e2) < 1e-9 &&
              std::abs((v[a] - v[c]).norm() - e2) < 1e-9) {
            std::array<int, 3> f{a, b, c};
            if ((v[b] - v[a]).cross(v[c] - v[a]).dot(v[a] + v[b] + v[c]) < 0) std::swap(f[1], f[2]);
            faces.push_back(f);
          }
        }
  }
};

}  // namespace

int motioncal_cell(const Vec3& dir) {
  const Vec3 u = dir.normalized();
  const double lat = std::asin(std::clamp(u.z(), -1.0, 1.0)) * kDeg;
  const double lon = std::atan2(u.y(), u.x()) + M_PI;  // 0..2π
  for (const Band& b : kBands) {
    if (lat > b.lat_hi || lat < b.lat_lo) continue;
    if (lat == b.lat_lo && b.lat_lo != -90 && lat != 0) continue;  // edges belong to the band nearer the equator
    const int k = std::min(b.count - 1, static_cast<int>(lon / (2 * M_PI) * b.count));
    return b.first + k;
  }
  return 99;
}

namespace {

// The edge normals of the 20 faces and of their 4 sub-triangles, computed once: a direction
// is then tested with three dot products per triangle (the same cross products, so the same section).
struct GeodesicTable {
  struct Tri {
    Vec3 n[3];  // p×q, q×r, r×p
    bool contains(const Vec3& d) const {
      const double e = -1e-12;
      return n[0].dot(d) >= e && n[1].dot(d) >= e && n[2].dot(d) >= e;
    }
  };
  struct Face {
    Tri whole;
    Tri sub[4];
  };
  std::vector<Face> faces;
  static Tri tri(const Vec3& p, const Vec3& q, const Vec3& r) { return Tri{{p.cross(q), q.cross(r), r.cross(p)}}; }
  GeodesicTable() {
    const Icosa ico;
    for (const auto& f : ico.faces) {
      const Vec3 &a = ico.v[f[0]], &b = ico.v[f[1]], &c = ico.v[f[2]];
      const Vec3 mab = (a + b).normalized(), mbc = (b + c).normalized(), mca = (c + a).normalized();
      faces.push_back(Face{tri(a, b, c), {tri(a, mab, mca), tri(mab, b, mbc), tri(mca, mbc, c), tri(mab, mbc, mca)}});
    }
  }
};

}  // namespace

int geodesic_section(const Vec3& dir) {
  static const GeodesicTable table;
  const Vec3 d = dir.normalized();
  for (std::size_t f = 0; f < table.faces.size(); ++f) {
    const GeodesicTable::Face& face = table.faces[f];
    if (!face.whole.contains(d)) continue;
    for (int s = 0; s < 4; ++s)
      if (face.sub[s].contains(d)) return static_cast<int>(4 * f) + s;
    return static_cast<int>(4 * f) + 3;
  }
  return 0;
}

SphereCoverage sphere_coverage(std::span<const Vec3> cal, unsigned threads) {
  SphereCoverage c;
  if (cal.empty()) return c;
  // The cell and section of each direction (asin, atan2, the face search: most of the cost) on
  // `threads` threads; the sums below stay one pass in order, so every figure is as serial.
  std::vector<std::uint8_t> cell(cal.size()), section(cal.size());
  detail::parallel_chunks(cal.size(), threads, [&](unsigned, std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i < hi; ++i) {
      cell[i] = static_cast<std::uint8_t>(motioncal_cell(cal[i]));
      section[i] = static_cast<std::uint8_t>(geodesic_section(cal[i]));
    }
  });
  std::array<Vec3, 100> sum;
  sum.fill(Vec3::Zero());
  double mean = 0;
  for (const Vec3& v : cal) mean += v.norm();
  mean /= static_cast<double>(cal.size());
  double var = 0;
  for (std::size_t i = 0; i < cal.size(); ++i) {
    const Vec3& v = cal[i];
    const int k = cell[i];
    ++c.cells[k];
    sum[k] += v;
    c.geodesic[section[i]] = true;
    var += std::pow(v.norm() - mean, 2);
  }
  c.variance_pct = 100 * std::sqrt(var / static_cast<double>(cal.size())) / mean;
  c.fit_error_pct = c.variance_pct;
  c.gaps_pct = 0;
  Vec3 wob = Vec3::Zero();
  for (int k = 0; k < 100; ++k) {
    const int n = c.cells[k];
    c.gaps_pct += n == 0 ? 1.0 : n == 1 ? 0.2 : n == 2 ? 0.01 : 0.0;
    if (n > 0) {
      ++c.occupied;
      wob += sum[k] / n - cell_centre(k) * mean;
    }
  }
  if (c.occupied > 0) c.wobble_pct = 100 * (wob / c.occupied).norm() / mean;
  c.geodesic_hit = static_cast<int>(std::count(c.geodesic.begin(), c.geodesic.end(), true));
  return c;
}

std::string describe_direction(const Vec3& f) {
  const Vec3 u = f.normalized();
  // Which way each axis points for a reading along u (FRD; a still board reads "up").
  struct Face {
    Vec3 d;
    const char* name;
  };
  static const Face faces[] = {{Vec3(0, 0, -1), "level"},      {Vec3(0, 0, 1), "upside down"},
                               {Vec3(-1, 0, 0), "nose down"},  {Vec3(1, 0, 0), "nose up"},
                               {Vec3(0, -1, 0), "right side down"}, {Vec3(0, 1, 0), "left side down"}};
  std::vector<std::pair<double, const char*>> near;
  for (const Face& fc : faces) {
    const double c = u.dot(fc.d);
    if (c > 0.3) near.emplace_back(c, fc.name);
  }
  std::sort(near.begin(), near.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (near.size() == 1 || (near.size() > 1 && near[0].first > 0.95)) return near[0].second;
  if (near.size() == 2) {
    const double ang = std::atan2(near[1].first, near[0].first) * kDeg;
    return "tilted " + fmt::format("{:.0f}", ang) + " deg from " + near[0].second + " toward " + near[1].second;
  }
  if (near.size() >= 3) return std::string("on a corner between ") + near[0].second + ", " + near[1].second + " and " + near[2].second;
  return "other";
}

std::string describe_field_pose(const Vec3& sensor_dir, double inclination_deg) {
  const double inc = inclination_deg / kDeg;
  const Vec3 f(std::cos(inc), 0, std::sin(inc));  // NED, magnetic north
  // Every attitude that puts the direction on the field differs by a turn about the field; the
  // one with the least pitch and roll is the easiest to hold (the heading is free to choose).
  const Mat3 R0 = Eigen::Quaterniond::FromTwoVectors(sensor_dir.normalized(), f).toRotationMatrix();  // body -> NED
  double yaw = 0, pitch = 0, roll = 0, best = 1e9;
  for (int k = 0; k < 72; ++k) {
    const Mat3 R = Eigen::AngleAxisd(k * 5.0 / kDeg, f).toRotationMatrix() * R0;
    const double p = -std::asin(std::clamp(R(2, 0), -1.0, 1.0)) * kDeg, r = std::atan2(R(2, 1), R(2, 2)) * kDeg;
    if (std::abs(p) + std::abs(r) < best) best = std::abs(p) + std::abs(r), yaw = std::atan2(R(1, 0), R(0, 0)) * kDeg, pitch = p, roll = r;
  }
  static const char* kCompass[8] = {"north", "north-east", "east", "south-east", "south", "south-west", "west", "north-west"};
  const int sector = static_cast<int>(std::lround((yaw < 0 ? yaw + 360 : yaw) / 45.0)) % 8;
  std::string s = "point the nose (magnetic) " + std::string(kCompass[sector]);
  if (std::abs(pitch) >= 5) s += " and " + fmt::format("{:.0f}", std::abs(pitch)) + " deg " + (pitch > 0 ? "up" : "down");
  else s += ", level";
  if (std::abs(roll) >= 5)
    s += ", " + std::string(roll > 0 ? "right" : "left") + " side " + fmt::format("{:.0f}", std::min(std::abs(roll), 90.0)) + " deg down" +
         (std::abs(roll) > 90 ? " and on past upside down to " + fmt::format("{:.0f}", std::abs(roll)) + " deg of roll" : "");
  return s + fmt::format(" (heading {:.0f}", yaw < 0 ? yaw + 360 : yaw) + fmt::format(", pitch {:+.0f}", pitch) + fmt::format(", roll {:+.0f} deg)", roll);
}

namespace {

// Direction error (worst over `dirs`, 1σ, degrees) of calibrated vectors under cov.
double worst_direction_error_deg(const SensorModel& m, const std::vector<double>& p, const Eigen::MatrixXd& cov,
                                 const std::vector<Vec3>& dirs, double target) {
  const int n = m.num_params();
  if (cov.rows() != n) return 0;
  const Affine a = m.affine(p.data());
  double worst = 0;
  for (const Vec3& d : dirs) {
    const Vec3 u = d.normalized();
    const Vec3 x = a.invert(target * u);
    const Eigen::MatrixXd J = detail::numeric_jacobian(
        [&](const std::vector<double>& q) { return Eigen::VectorXd(m.apply(q.data(), x).normalized()); }, p);
    const Mat3 P = Mat3::Identity() - u * u.transpose();
    const Mat3 S = P * (J * cov * J.transpose()) * P;
    worst = std::max(worst, std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Mat3>(S).eigenvalues().maxCoeff())));
  }
  return worst * kDeg;
}

std::vector<Vec3> candidates() {
  std::vector<Vec3> c;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) c.push_back(Vec3(x, y, z).normalized());
  return c;
}

// A pose within 15 deg of a point already held (it would count as the same orientation).
bool held_already(const std::vector<PointReport>& points, const Vec3& u) {
  for (const PointReport& p : points)
    if (p.calibrated.norm() > 0 && std::acos(std::clamp(p.calibrated.normalized().dot(u.normalized()), -1.0, 1.0)) * kDeg < 15.0)
      return true;
  return false;
}

// Information J_uᵀJ_u of one more still point along u (∂|c|/∂p), at p.
Eigen::MatrixXd point_information(const SensorModel& m, const std::vector<double>& p, const Vec3& u, double target) {
  const Vec3 x = m.affine(p.data()).invert(target * u.normalized());
  const Eigen::MatrixXd J = detail::numeric_jacobian(
      [&](const std::vector<double>& q) { return Eigen::VectorXd::Constant(1, m.apply(q.data(), x).norm()); }, p);
  return J.transpose() * J;  // J is 1 x n: the row of ∂|c|/∂p
}

// Smallest eigenvalue of the Jacobi-scaled information: how well the worst combination is seen.
double weakest(const Eigen::MatrixXd& H) {
  Eigen::VectorXd d = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd S = d.asDiagonal() * H * d.asDiagonal();
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S).eigenvalues().minCoeff();
}

// Whose check: a firmware's, or imucal's own.
using CheckedBy = std::optional<Firmware>;
constexpr CheckedBy kImucal = std::nullopt;

void add(Quality* q, const std::string& name, CheckedBy by, double value, const std::string& unit,
         const std::string& threshold, bool pass, const std::string& what) {
  Check c{name, by ? std::string(to_string(*by)) : "imucal", value, unit, threshold, pass, "", by};
  const std::string firm = by ? std::string(display_name(*by)) : "imucal";
  c.message = firm + (pass ? " passes: " : " would fail: ") + what;
  q->checks.push_back(c);
}

// What every step of assess() reads.
struct Judging {
  const SensorResult& r;
  const QualityContext& ctx;
  const Calibration& cal;
  const Affine& a;
  const SensorModel* model;     // the fitted model, when the registry has it
  double t_fit;                 // the target in the space the fit was solved in
  bool si;                      // raw m/s^2 or gauss: the firmware checks apply
  std::vector<Vec3> sphere;     // 200 evenly spread directions
};

std::vector<Vec3> fibonacci_sphere(int n) {
  std::vector<Vec3> d;
  const double ga = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - (2 * i + 1.0) / n, rr = std::sqrt(1 - z * z);
    d.emplace_back(rr * std::cos(ga * i), rr * std::sin(ga * i), z);
  }
  return d;
}

// The candidate pose (not held yet) that raises the weakest-seen combination of H most;
// best < 0 when every candidate is held.
std::pair<double, Vec3> best_next_pose(const SensorModel& m, const std::vector<double>& p, const Eigen::MatrixXd& H,
                                       const std::vector<PointReport>& points, double target, double scale) {
  double best = -1;
  Vec3 best_u = Vec3::UnitZ();
  for (const Vec3& u : candidates()) {
    if (held_already(points, u)) continue;  // the live screen refuses a repeat; "next pose: left side down" confused
    const double w = weakest(H + point_information(m, p, u, target) / scale);
    if (w > best) best = w, best_u = u;
  }
  return {best, best_u};
}

// Accelerometer: faces held, the course's poses, the conditioning.
void accel_coverage_checks(const Judging& j, Quality* q) {
  const SensorResult& r = j.r;
  static const char* names[] = {"+x (nose up)", "-x (nose down)", "+y (left side down)", "-y (right side down)",
                                "+z (upside down)", "-z (level)"};
  for (const PointReport& p : r.points) {
    const Vec3 u = p.calibrated.normalized();
    for (int ax = 0; ax < 3; ++ax) {
      for (int s = 0; s < 2; ++s) {
        const double c = (s == 0 ? 1 : -1) * u(ax);
        const std::string nm = names[2 * ax + s];
        if (c > std::cos(20 / kDeg) && std::find(q->faces_covered.begin(), q->faces_covered.end(), nm) == q->faces_covered.end())
          q->faces_covered.push_back(nm);
      }
    }
  }
  add(q, "faces", kImucal, static_cast<double>(q->faces_covered.size()), "of 6", ">= 6 for every axis both ways",
      q->faces_covered.size() >= 6, std::to_string(q->faces_covered.size()) + " of the 6 faces held");
  add(q, "course_poses", kImucal, static_cast<double>(r.poses_covered.size()), "of 10", ">= 10 (the course)",
      r.poses_covered.size() >= 10, std::to_string(r.poses_covered.size()) + " of the course's 10 poses held");
  add(q, "condition", kImucal, r.summary.condition, "", "< 1e6", r.summary.condition < 1e6,
      "information condition " + fmt::format("{:.3g}", r.summary.condition));
}

// The sensor's slot in `fw`'s numbering (the log's, else its instance), for the parameter names.
int slot_in(const Judging& j, Firmware fw) {
  const std::optional<DeviceSlot>& d = j.ctx.device;
  return d && d->firmware == fw && d->slot >= 0 ? d->slot : j.cal.sensor.instance;
}
// ArduPilot's instance suffix: "" for slot 0, else slot + 1 (COMPASS_OFS2_X, INS_ACC3OFFS_X).
std::string ap_n(int slot) { return slot <= 0 ? std::string() : std::to_string(slot + 1); }

// ArduPilot: mean squared residual < 0.1 (m/s²)², |offset| <= g, scale 0.8 .. 1.2; PX4: |offset| <= g, scale > 0.
void accel_firmware_checks(const Judging& j, Quality* q) {
  const double g = j.r.target.value;
  const double ms = j.r.after.rms * j.r.after.rms;
  add(q, "residual_ms", Firmware::kArduPilot, ms, "(m/s^2)^2", "< 0.1", ms < 0.1,
      "mean squared residual " + fmt::format("{:.3g}", ms) + (ms < 0.1 ? " < 0.1" : " >= 0.1") + " (m/s^2)^2");
  for (int i = 0; i < 3; ++i) {
    const char ax = static_cast<char>('x' + i);
    const double off = -j.a.b(i), k = j.a.M(i, i);
    const std::string xs(1, ax), X(1, static_cast<char>(std::toupper(ax)));
    const std::string ap = "INS_ACC" + ap_n(slot_in(j, Firmware::kArduPilot)), px = "CAL_ACC" + std::to_string(slot_in(j, Firmware::kPx4));
    add(q, "offset_" + xs, Firmware::kArduPilot, off, "m/s^2", "|offset| <= " + fmt::format("{:.5g}", g), std::abs(off) <= g,
        ap + "OFFS_" + X + " " + fmt::format("{:.4g}", off));
    add(q, "scale_" + xs, Firmware::kArduPilot, k, "", "0.8 .. 1.2", k >= 0.8 && k <= 1.2,
        ap + "SCAL_" + X + " " + fmt::format("{:.4g}", k));
    add(q, "offset_" + xs, Firmware::kPx4, off, "m/s^2", "|offset| <= " + fmt::format("{:.5g}", g), std::abs(off) <= g,
        px + "_" + X + "OFF " + fmt::format("{:.4g}", off));
    add(q, "scale_" + xs, Firmware::kPx4, k, "", "> 0", k > 0, px + "_" + X + "SCALE " + fmt::format("{:.4g}", k));
  }
}

// The tilt error the σ imply, and the advisor: which pose raises the weakest-seen combination most.
void accel_uncertainty(const Judging& j, Quality* q) {
  const SensorModel& m = *j.model;
  const Calibration& cal = j.cal;
  q->tilt_error_deg = worst_direction_error_deg(m, cal.params, cal.covariance, j.sphere, j.t_fit);
  if (cal.covariance.rows() != m.num_params()) return;
  const Eigen::MatrixXd H = cal.covariance.inverse();
  const double sig2 = std::max(1e-12, j.r.after.rms * j.r.after.rms);
  const auto [best, best_u] = best_next_pose(m, cal.params, H, j.r.points, j.t_fit, sig2);
  const Eigen::MatrixXd Hn = H + point_information(m, cal.params, best_u, j.t_fit) / sig2;
  const Eigen::MatrixXd Cn = Hn.inverse();
  const double tilt_after = worst_direction_error_deg(m, cal.params, Cn, j.sphere, j.t_fit);
  // Only worth saying when one more pose helps noticeably.
  if (best >= 0 && tilt_after < 0.9 * q->tilt_error_deg) {
    q->advice.push_back("next pose: " + describe_direction(best_u) + " (worst-case tilt error " +
                        fmt::format("{:.3g}", q->tilt_error_deg) + " -> " + fmt::format("{:.3g}", tilt_after) + " deg)");
  }
}

// Would the full misalignment model be seen with these poses?
void misalign_advice(const Judging& j, Quality* q) {
  if (j.ctx.registry == nullptr || j.cal.model == "misalign") return;
  auto mm = j.ctx.registry->model("misalign");
  if (!mm) return;
  const SensorModel& mis = **mm;
  const double g = j.r.target.value;
  const std::vector<double> pm = mis.from_affine(j.a);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(mis.num_params(), mis.num_params());
  for (const PointReport& p : j.r.points) H += point_information(mis, pm, p.calibrated, g);
  if (weakest(H) >= 1e-4) return;
  // "add a pose left side down" with it held: candidates held already are skipped.
  const auto [best, best_u] = best_next_pose(mis, pm, H, j.r.points, g, 1.0);
  if (best >= 0) q->advice.push_back("these poses leave the axis misalignment poorly observed (the full model "
                                     "'misalign' would be rank-deficient, chiefly txy between x and y): add a pose " +
                                     describe_direction(best_u));
}

void judge_accel(const Judging& j, Quality* q) {
  accel_coverage_checks(j, q);
  if (j.si) accel_firmware_checks(j, q);
  if (j.model == nullptr) return;
  accel_uncertainty(j, q);
  misalign_advice(j, q);
}

// Magnetometer: MotionCal's coverage numbers and ArduPilot's geodesic sections.
void mag_coverage_checks(const Judging& j, std::span<const Vec3> raw, Quality* q) {
  std::vector<Vec3> c;
  const std::size_t stride = detail::subsample_stride(raw.size(), 200000);
  for (std::size_t i = 0; i < raw.size(); i += stride) c.push_back(j.a.apply(raw[i]));
  q->sphere = sphere_coverage(c, j.ctx.threads);
  // Fit error: the residual of |c| against the target, relative (MotionCal's own number is
  // its solver's eigenvalue error, which this replaces).
  q->sphere->fit_error_pct = 100 * j.r.after.rms / j.t_fit;
  const SphereCoverage& s = *q->sphere;
  // A flight fit matches the field's vector, not its size over a sphere: its coverage is shown,
  // not judged (what the flight determined is its own report).
  const bool flight = j.r.method == "flight";
  auto limit = [&](const char* sphere_limit) { return flight ? std::string("display only (flight fit)") : std::string(sphere_limit); };
  add(q, "gaps", kImucal, s.gaps_pct, "%", limit("< 15 (MotionCal's Send Cal)"), flight || s.gaps_pct < 15,
      "gaps " + fmt::format("{:.1f}", s.gaps_pct) + " %");
  add(q, "variance", kImucal, s.variance_pct, "%", limit("< 4.5"), flight || s.variance_pct < 4.5,
      "variance " + fmt::format("{:.2f}", s.variance_pct) + " %");
  add(q, "wobble", kImucal, s.wobble_pct, "%", limit("< 4"), flight || s.wobble_pct < 4, "wobble " + fmt::format("{:.2f}", s.wobble_pct) + " %");
  add(q, "fit_error", kImucal, s.fit_error_pct, "%", "< 5", s.fit_error_pct < 5, "fit error " + fmt::format("{:.2f}", s.fit_error_pct) + " %");
  add(q, "geodesic", Firmware::kArduPilot, s.geodesic_hit, "of 80", "display only", true,
      std::to_string(s.geodesic_hit) + " of 80 sections hit");
}

// The fitted field's size: RMS, radius against the firmwares' ranges and the WMM.
void mag_radius_checks(const Judging& j, Quality* q) {
  const SensorResult& r = j.r;
  // Gauss from the calibrated unit (normalized results scale by the mean norm).
  const double to_gauss = j.cal.normalized ? r.target.mean_norm : 1.0;
  // Raw-space radius: geometric mean of the semi-axes of the raw ellipsoid, gauss.
  const double radius = (j.cal.normalized ? 1.0 : r.target.value) / std::cbrt(j.a.M.determinant());
  const double rms_mG = r.after.rms * to_gauss * 1000;
  add(q, "fitness", Firmware::kArduPilot, rms_mG, "mGauss", "<= 16 (COMPASS_CAL_FIT default)", rms_mG <= 16,
      "RMS " + fmt::format("{:.3g}", rms_mG) + (rms_mG <= 16 ? " <= 16" : " > 16") + " mGauss");
  add(q, "radius", Firmware::kPx4, radius, "gauss", "0.2 .. 0.7", radius >= 0.2 && radius < 0.7,
      "radius " + fmt::format("{:.3f}", radius) + " G");
  add(q, "radius", Firmware::kArduPilot, radius * 1000, "mGauss", "150 .. 950", radius * 1000 > 150 && radius * 1000 < 950,
      "radius " + fmt::format("{:.0f}", radius * 1000) + " mGauss");
  if (!j.ctx.field) return;
  const double ratio = j.ctx.field->F_gauss() / radius;
  add(q, "radius_vs_wmm", Firmware::kArduPilot, ratio, "", "1/1.5 .. 1.5", ratio >= 1 / 1.5 && ratio <= 1.5,
      "WMM field / fitted radius " + fmt::format("{:.3f}", ratio) + " (expected " + fmt::format("{:.0f}", j.ctx.field->F_nT / 100) + " mGauss)");
  if (ratio < 0.2 || ratio > 5)
    q->advice.push_back("the field is " + fmt::format("{:.2f}", 1 / ratio) + " x the WMM value: wrong units (mG read as gauss?) or a strong magnet nearby");
}

// Offsets against both firmwares' limits, and ArduPilot's DIA/ODI after the scalar scale is taken out.
void mag_offset_checks(const Judging& j, Quality* q) {
  const Affine& a = j.a;
  // ArduPilot corrects after turning the compass into the body frame: its COMPASS_OFS and DIA/ODI
  // are R·b and R·M·Rᵀ (as exported); PX4's CAL_MAGn_* stay in the compass's axes.
  Affine ap = a;
  if (const SensorFrame& f = j.cal.frame; !f.identity()) ap.M = f.body_from_raw * a.M * f.body_from_raw.transpose(), ap.b = f.body_from_raw * a.b;
  for (int i = 0; i < 3; ++i) {
    const double ofs_mG = 1000 * ap.b(i);
    const std::string X(1, static_cast<char>('X' + i)), x(1, static_cast<char>('x' + i));
    add(q, "offset_" + x, Firmware::kArduPilot, ofs_mG, "mGauss", "|OFS| < 1800 (COMPASS_OFFS_MAX)",
        std::abs(ofs_mG) < 1800, "COMPASS_OFS" + ap_n(slot_in(j, Firmware::kArduPilot)) + "_" + X + " " + fmt::format("{:.0f}", ofs_mG) + " mGauss");
    add(q, "offset_" + x, Firmware::kPx4, -a.b(i), "gauss", "|OFF| < 1.3 (saturation warning)", std::abs(a.b(i)) < 1.3,
        "CAL_MAG" + std::to_string(slot_in(j, Firmware::kPx4)) + "_" + X + "OFF " + fmt::format("{:.3f}", -a.b(i)) + " G");
  }
  const Mat3 Ms = ap.M * (j.cal.normalized ? j.r.target.mean_norm : 1.0);
  const double sc = std::cbrt(Ms.determinant());
  const Mat3 D = Ms / (sc > 0 ? sc : 1);
  bool diag_ok = true;
  for (int i = 0; i < 3; ++i) diag_ok = diag_ok && D(i, i) > 0.2 && D(i, i) < 5.0;
  const bool odi_ok = std::abs(D(0, 1)) < 1 && std::abs(D(0, 2)) < 1 && std::abs(D(1, 2)) < 1;
  add(q, "diagonal", Firmware::kArduPilot, D.diagonal().minCoeff(), "", "0.2 .. 5.0", diag_ok, "COMPASS_DIA in range");
  add(q, "off_diagonal", Firmware::kArduPilot, std::max({std::abs(D(0, 1)), std::abs(D(0, 2)), std::abs(D(1, 2))}), "", "< 1.0",
      odi_ok, "COMPASS_ODI in range");
}

// The emptiest region when the gaps fail: the empty cell farthest from any occupied one.
void fill_gaps_advice(const SphereCoverage& s, double inclination_deg, Quality* q) {
  if (s.gaps_pct < 15) return;
  int best = -1;
  double best_d = -1;
  for (int k = 0; k < 100; ++k) {
    if (s.cells[k] > 0) continue;
    double nearest = 10;
    for (int i = 0; i < 100; ++i)
      if (s.cells[i] > 0) nearest = std::min(nearest, (cell_centre(k) - cell_centre(i)).norm());
    if (nearest > best_d) best_d = nearest, best = k;
  }
  if (best >= 0) q->advice.push_back("fill the empty part of the sphere: " + describe_field_pose(cell_centre(best), inclination_deg));
}

void judge_mag(const Judging& j, std::span<const Vec3> raw, Quality* q) {
  mag_coverage_checks(j, raw, q);
  if (j.si) {
    mag_radius_checks(j, q);
    mag_offset_checks(j, q);
  }
  // The heading error grows with the inclination: the WMM's, else the dip the run measured.
  const QualityContext& ctx = j.ctx;
  q->inclination_deg = ctx.field ? ctx.field->I_deg : ctx.measured_inclination_deg.value_or(0.0);
  q->inclination_source = ctx.field ? "wmm" : ctx.measured_inclination_deg ? "measured" : "none";
  if (j.model != nullptr) {
    const double perp = worst_direction_error_deg(*j.model, j.cal.params, j.cal.covariance, j.sphere, j.t_fit);
    q->heading_error_deg = perp / std::max(0.05, std::cos(q->inclination_deg / kDeg));
  }
  if (j.r.method != "flight") fill_gaps_advice(*q->sphere, q->inclination_deg, q);
}

// One line: what each firmware would say, and imucal's own failures.
std::string verdict(const Quality& q, bool si) {
  std::string px4_fail, ap_fail, im_fail;
  for (const Check& c : q.checks) {
    if (c.pass) continue;
    std::string& s = c.firmware == Firmware::kPx4 ? px4_fail : c.firmware == Firmware::kArduPilot ? ap_fail : im_fail;
    const std::string m = c.message.substr(c.message.find(": ") + 2);
    s += (s.empty() ? "" : "; ") + m;
  }
  const std::string im = im_fail.empty() ? std::string() : " imucal: " + im_fail + ".";
  if (!si) return "raw-count data: firmware checks do not apply." + im;
  auto part = [&](const char* who, const std::string& f) { return std::string(who) + (f.empty() ? " would accept" : " would fail: " + f); };
  return part("PX4", px4_fail) + ". " + part("ArduPilot", ap_fail) + "." + im;
}

}  // namespace

Quality assess(const SensorResult& r, std::span<const Vec3> raw, const QualityContext& ctx) {
  Quality q;
  const Calibration& cal = r.calibration;
  const SensorModel* model = nullptr;
  if (ctx.registry != nullptr) {
    if (auto m = ctx.registry->model(cal.model)) model = *m;
  }
  // The σ of the fit in the space it was solved in; directions do not depend on scale.
  const Judging j{r,
                  ctx,
                  cal,
                  cal.affine,
                  model,
                  cal.normalized ? 1.0 : r.target.value,
                  cal.raw_unit_kind() == Unit::kMps2 || cal.raw_unit_kind() == Unit::kGauss,
                  fibonacci_sphere(200)};
  if (cal.sensor.kind == SensorKind::kAccel) judge_accel(j, &q);
  else if (cal.sensor.kind == SensorKind::kMag) judge_mag(j, raw, &q);
  q.verdict = verdict(q, j.si);
  return q;
}

}  // namespace imucal

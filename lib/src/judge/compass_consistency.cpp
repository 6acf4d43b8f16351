// Several compasses after their calibrations: ArduPilot's consistency check (AP_Compass
// consistent(): 3-D angle, XY angle, XY length difference) between every pair and against the
// WMM vector, the rotation search, which to trust and the priority to give them.

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "detail/robust_stats.hpp"
#include "imucal/compass_check.hpp"
#include "imucal/pipeline.hpp"
#include "judge/compass_match.hpp"

namespace imucal {

namespace {

constexpr std::size_t kMaxPairs = 5000;
constexpr std::int64_t kMaxGapUs = 50000;  // samples of two compasses this close count as one moment
constexpr int kArduPilotSlots = 3;          // COMPASS_OFS..OFS3, USE..USE3, PRIO1..3_ID, ORIENT..ORIENT3

SpreadStats spread(std::vector<double> v) {
  SpreadStats s;
  if (v.empty()) return s;
  s.max = *std::max_element(v.begin(), v.end());
  s.p95 = detail::percentile_inplace(v, 0.95);
  s.median = detail::median_inplace(v);
  return s;
}

CompassComparison compare(SensorId a, SensorId b, const std::vector<Vec3>& va, const std::vector<Vec3>& vb, const CompassThresholds& th) {
  CompassComparison c;
  c.a = a, c.b = b;
  c.samples = va.size();
  std::vector<double> xyz, xy, len;
  std::size_t fails = 0;
  double ss = 0;
  for (std::size_t k = 0; k < va.size(); ++k) {
    const detail::PairFigures f = detail::pair_figures(va[k], vb[k]);
    xyz.push_back(f.xyz_angle_deg), xy.push_back(f.xy_angle_deg), len.push_back(f.xy_length_diff_gauss);
    if (f.xyz_angle_deg > th.max_xyz_angle_deg || f.xy_angle_deg > th.max_xy_angle_deg || f.xy_length_diff_gauss > th.max_xy_length_diff_gauss)
      ++fails;
    ss += (va[k] - vb[k]).squaredNorm();
  }
  if (va.empty()) return c;
  c.xyz_angle_deg = spread(std::move(xyz)), c.xy_angle_deg = spread(std::move(xy)), c.xy_length_diff_gauss = spread(std::move(len));
  c.vector_rms_gauss = std::sqrt(ss / static_cast<double>(va.size()));
  c.fail_fraction = static_cast<double>(fails) / static_cast<double>(va.size());
  c.consistent = c.fail_fraction <= th.max_fail_fraction;
  return c;
}

CompassComparison compare_pair(const CompassInput& a, const CompassInput& b, const CompassThresholds& th) {
  std::vector<Vec3> va, vb;
  for (auto [i, j] : detail::match_times(a.calibrated, b.calibrated, kMaxGapUs, kMaxPairs))
    va.push_back(a.calibrated[i].value), vb.push_back(b.calibrated[j].value);
  return compare(a.id, b.id, va, vb, th);
}

CompassComparison compare_wmm(const CompassInput& a, const CompassReference& ref, const detail::AttitudeTrack& track,
                              const CompassThresholds& th) {
  std::vector<std::size_t> idx;
  std::vector<Vec3> e = detail::reference_vectors(a.calibrated, ref, track, a.lag_s, kMaxPairs, &idx), va;
  for (std::size_t i : idx) va.push_back(a.calibrated[i].value);
  return compare(a.id, SensorId{SensorKind::kMag, -1}, va, e, th);
}

// ArduPilot's per-slot suffix: "", "2", "3".
std::string ap_suffix(int slot) { return slot <= 0 ? std::string() : std::to_string(slot + 1); }
int slot_of(const CompassInput& c) { return c.slot >= 0 ? c.slot : c.id.instance; }

RotationCheck rotation_of(const CompassInput& c, std::span<const CompassInput> all, const std::optional<CompassReference>& ref,
                          const detail::AttitudeTrack* track, const CompassThresholds& th, bool ap, bool px4) {
  std::vector<Vec3> raw, e;
  std::string from;
  if (ref) {
    std::vector<std::size_t> idx;
    e = detail::reference_vectors(c.raw, *ref, *track, c.lag_s, kMaxPairs, &idx);
    for (std::size_t i : idx) raw.push_back(c.raw[i].value);
    from = "wmm";
  } else if (&c != &all.front()) {
    for (auto [i, j] : detail::match_times(c.raw, all.front().calibrated, kMaxGapUs, kMaxPairs))
      raw.push_back(c.raw[i].value), e.push_back(all.front().calibrated[j].value);
    from = sensor_name(all.front().id);
  }
  RotationCheck rc = detail::search_rotation(raw, e, th);
  rc.id = c.id;
  rc.reference = from;
  rc.current_orient_id = c.orient_id;
  if (!rc.wrong) return rc;
  const SensorRotation* cur = ardupilot_rotation(c.orient_id);
  const SensorRotation* rel = ardupilot_rotation(rc.best_relative_id);
  const int slot = slot_of(c);
  if (!ap) {  // PX4 alone: CAL_MAGn_ROT, whose list is ArduPilot's up to 40
    const SensorRotation* s = cur ? ardupilot_rotation_of(rel->matrix() * cur->matrix()) : nullptr;
    if (s && s->id <= 40)
      rc.suggested_orient_id = s->id, rc.suggestion = fmt::format("CAL_MAG{}_ROT = {} ({})", slot, s->id, s->name);
    else
      rc.suggestion = fmt::format("rotate by {} after CAL_MAG{}_ROT = {} (no rotation PX4 lists is both)", rel->name, slot, c.orient_id);
    return rc;
  }
  if (slot >= kArduPilotSlots) {  // ArduPilot has no COMPASS_ORIENT4: the rotation in words, PX4's CAL_MAG3_ROT
    rc.suggestion = fmt::format("rotate by {} (ArduPilot has no rotation parameter for a fourth compass)", rel->name);
    const SensorRotation* s = cur ? ardupilot_rotation_of(rel->matrix() * cur->matrix()) : nullptr;
    if (px4 && s && s->id <= 40) rc.suggested_orient_id = s->id, rc.suggestion += fmt::format("; PX4 CAL_MAG{}_ROT = {}", slot, s->id);
    return rc;
  }
  if (!cur) {  // a custom rotation (100+): say what to add to it
    rc.suggestion = fmt::format("rotate by {} after the custom COMPASS_ORIENT{} = {}", rel->name, ap_suffix(slot), c.orient_id);
    return rc;
  }
  const Mat3 want = rel->matrix() * cur->matrix();
  if (const SensorRotation* s = ardupilot_rotation_of(want)) {
    rc.suggested_orient_id = s->id;
    rc.suggestion = fmt::format("COMPASS_ORIENT{} = {} ({})", ap_suffix(slot), s->id, s->name);
    if (px4 && s->id <= 40) rc.suggestion += fmt::format("; PX4 CAL_MAG{}_ROT = {}", slot, s->id);  // PX4's list agrees up to 40
  } else {
    rc.suggestion = fmt::format("rotate by {} after COMPASS_ORIENT{} = {} (no listed rotation is both)", rel->name, ap_suffix(slot), c.orient_id);
  }
  return rc;
}

}  // namespace

CompassReport check_compasses(std::span<const CompassInput> compasses, const std::optional<CompassReference>& reference,
                              const std::string& firmware, const CompassThresholds& th) {
  return detail::check_compasses(compasses, reference, nullptr, firmware, th);
}

}  // namespace imucal

namespace imucal::detail {

CompassReport check_compasses(std::span<const CompassInput> compasses, const std::optional<CompassReference>& reference,
                              const AttitudeTrack* given_track, const std::string& firmware, const CompassThresholds& th) {
  std::optional<AttitudeTrack> own;
  if (reference && !given_track) own.emplace(reference->attitude);
  const AttitudeTrack* track = given_track ? given_track : own ? &*own : nullptr;
  CompassReport r;
  r.thresholds = th;
  r.reference = reference ? "wmm" : (compasses.size() > 1 ? sensor_name(compasses.front().id) : "none");
  for (std::size_t i = 0; i < compasses.size(); ++i)
    for (std::size_t j = i + 1; j < compasses.size(); ++j) r.pairs.push_back(compare_pair(compasses[i], compasses[j], th));
  if (reference)
    for (const CompassInput& c : compasses) r.vs_reference.push_back(compare_wmm(c, *reference, *track, th));
  const bool ap = firmware.empty() || firmware == "ardupilot", px4 = firmware.empty() || firmware == "px4";
  for (const CompassInput& c : compasses) r.rotations.push_back(rotation_of(c, compasses, reference, track, th, ap, px4));

  // Without the WMM vector a compass is judged against the other compasses calibrated here; one
  // not calibrated here (compared as logged) gets no verdict either way.
  std::size_t calibrated = 0;
  for (const CompassInput& c : compasses) calibrated += c.failed.empty() ? 1 : 0;
  auto is_calibrated = [&](SensorId id) {
    return std::any_of(compasses.begin(), compasses.end(), [&](const CompassInput& c) { return c.id == id && c.failed.empty(); });
  };
  for (std::size_t i = 0; i < compasses.size(); ++i) {
    const CompassInput& c = compasses[i];
    CompassRank k;
    k.id = c.id, k.device_id = c.device_id, k.slot = c.slot;
    k.quality_gauss = reference && r.vs_reference[i].samples ? r.vs_reference[i].vector_rms_gauss : c.fit_rms_gauss;
    k.trusted = true;
    std::vector<std::string> why;
    if (!c.failed.empty()) {
      k.trusted = false, k.judged = false;
      why.push_back("no verdict: not calibrated here (" + c.failed + ")");
    } else if (!reference && calibrated < 2) {
      k.trusted = false, k.judged = false;
      why.push_back("no verdict: no WMM vector (no attitude or position) and no other compass calibrated here to compare it with");
    }
    if (r.rotations[i].wrong) {
      k.trusted = false;
      why.push_back("mounted with the wrong rotation (" + r.rotations[i].suggestion + ")");
    }
    if (reference && r.vs_reference[i].samples && !r.vs_reference[i].consistent) {
      k.trusted = false;
      why.push_back(fmt::format("{}inconsistent with the WMM vector in {:.0f} % of the flight", k.judged ? "" : "as logged, ",
                                100 * r.vs_reference[i].fail_fraction));
    }
    // Against the others calibrated here: inconsistent with most of them (with one other, the worse of the two).
    std::size_t against = 0, others = 0;
    for (const CompassComparison& p : r.pairs) {
      if (!(p.a == c.id || p.b == c.id) || p.samples == 0 || !is_calibrated(p.a) || !is_calibrated(p.b)) continue;
      ++others;
      if (!p.consistent) ++against;
    }
    if (k.judged && !reference && others >= 2 && against * 2 > others) {
      k.trusted = false;
      why.push_back(fmt::format("inconsistent with {} of {} other compasses", against, others));
    }
    if (!k.judged) k.trusted = false;
    k.why = why.empty() ? "consistent" : fmt::format("{}", fmt::join(why, "; "));
    r.ranking.push_back(k);
  }
  // With two compasses and no reference, an inconsistent pair keeps the one that fits better.
  if (!reference && compasses.size() == 2 && !r.pairs.front().consistent && r.pairs.front().samples > 0) {
    CompassRank& worse = r.ranking[0].quality_gauss > r.ranking[1].quality_gauss ? r.ranking[0] : r.ranking[1];
    if (r.ranking[0].trusted && r.ranking[1].trusted) {
      worse.trusted = false;
      worse.why = "inconsistent with the other compass, which fits better";
    }
  }
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < r.ranking.size(); ++i)
    if (r.ranking[i].trusted) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return r.ranking[a].quality_gauss < r.ranking[b].quality_gauss; });
  for (std::size_t p = 0; p < order.size(); ++p) r.ranking[order[p]].priority = static_cast<int>(p) + 1;

  // ArduPilot calibrates three compasses (COMPASS_DEV_ID4..8 only list further detected ones):
  // COMPASS_PRIO1..3_ID, COMPASS_USE..USE3, COMPASS_PRIMARY 0..2.
  int ap_prio = 0;
  for (std::size_t p = 0; p < order.size() && ap; ++p) {
    const CompassRank& k = r.ranking[order[p]];
    if (k.device_id && slot_of(compasses[order[p]]) < kArduPilotSlots && ap_prio < kArduPilotSlots)
      r.suggestions.push_back(fmt::format("COMPASS_PRIO{}_ID = {}", ++ap_prio, k.device_id));
  }
  const auto ap_first = std::find_if(order.begin(), order.end(), [&](std::size_t i) { return slot_of(compasses[i]) < kArduPilotSlots; });
  if (ap && ap_first != order.end())
    r.suggestions.push_back(
        fmt::format("COMPASS_PRIMARY = {} (ArduPilot 4.0 and older; COMPASS_PRIOn_ID came with 4.1)", slot_of(compasses[*ap_first])));
  for (std::size_t i = 0; i < r.ranking.size(); ++i) {
    const CompassRank& k = r.ranking[i];
    const int slot = slot_of(compasses[i]);
    if (!k.judged) continue;  // no verdict, no parameter
    if (!k.trusted && ap && slot < kArduPilotSlots) r.suggestions.push_back(fmt::format("COMPASS_USE{} = 0", ap_suffix(slot)));
    if (px4) {
      static constexpr int kPrio[] = {100, 75, 50, 25};
      const int prio = k.trusted ? kPrio[std::min(k.priority - 1, 3)] : 0;
      r.suggestions.push_back(fmt::format("CAL_MAG{}_PRIO = {}", slot, prio));
    }
  }
  if (ap && std::any_of(compasses.begin(), compasses.end(), [](const CompassInput& c) { return slot_of(c) >= kArduPilotSlots; }))
    r.notes.push_back("ArduPilot calibrates three compasses (COMPASS_DEV_ID..ID3; COMPASS_DEV_ID4..8 only list further detected ones): "
                      "no COMPASS_ parameter is suggested for a fourth");
  for (const RotationCheck& rc : r.rotations)
    if (rc.wrong) r.suggestions.push_back(rc.suggestion);
  if (std::any_of(r.rotations.begin(), r.rotations.end(), [](const RotationCheck& rc) { return rc.wrong; }))
    r.notes.push_back(ap ? "COMPASS_ORIENTn applies to external compasses; an internal one follows AHRS_ORIENTATION"
                         : "CAL_MAGn_ROT applies to external compasses; an internal one (CAL_MAGn_ROT = -1) follows SENS_BOARD_ROT");
  if (r.rotations.size() && std::any_of(r.rotations.begin(), r.rotations.end(), [](const RotationCheck& rc) { return rc.wrong; }))
    r.notes.push_back("after changing a rotation, calibrate that compass again: its offsets and soft iron live in the rotated frame");
  return r;
}

}  // namespace imucal::detail

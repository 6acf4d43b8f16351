// --combine's compass matching: the same device id in every log (the firmware's driver id is
// the compass's identity; instances can change order between boots), else the same instance
// when a log names no ids; anything else is refused, naming the file.

#include "pipeline/combine_match.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "imucal/device_slot.hpp"

namespace imucal::detail {

namespace {

// The magnetometer plans of a run, in instance order.
std::vector<std::size_t> mag_plans(const PipelineRun& run) {
  std::vector<std::size_t> ix;
  for (std::size_t i = 0; i < run.plans.size(); ++i)
    if (run.plans[i].id.kind == SensorKind::kMag) ix.push_back(i);
  std::sort(ix.begin(), ix.end(), [&](std::size_t a, std::size_t b) { return run.plans[a].id.instance < run.plans[b].id.instance; });
  return ix;
}

std::string ids_text(const PipelineRun& run, const std::vector<std::size_t>& ix) {
  std::vector<std::string> t;
  for (std::size_t i : ix) {
    const SensorId id = run.plans[i].id;
    const std::uint32_t d = compass_device_id(run.recording, id);
    t.push_back(d ? fmt::format("{} id {}", sensor_name(id), d) : sensor_name(id) + " (no id)");
  }
  return t.empty() ? std::string("none") : fmt::format("{}", fmt::join(t, ", "));
}

}  // namespace

std::uint32_t compass_device_id(const Recording& rec, SensorId id) {
  if (auto it = rec.info.find(stream_key(id)); it != rec.info.end() && it->second.device_id != 0) return it->second.device_id;
  if (rec.firmware_kind() != Firmware::kArduPilot) return 0;
  auto p = rec.params.find(device_id_param(Firmware::kArduPilot, SensorKind::kMag, id.instance));
  return p != rec.params.end() && p->second > 0 ? static_cast<std::uint32_t>(p->second) : 0;
}

Expected<std::vector<CompassGroup>> match_compasses(const std::vector<PipelineRun>& runs) {
  const PipelineRun& first = runs.front();
  const std::vector<std::size_t> ref = mag_plans(first);
  if (ref.empty()) return make_error(ErrorCode::kInsufficientData, first.recording.path + ": no magnetometer to combine");
  bool by_id = true;
  for (const PipelineRun& run : runs)
    for (std::size_t i : mag_plans(run)) by_id = by_id && compass_device_id(run.recording, run.plans[i].id) != 0;
  std::vector<CompassGroup> groups;
  for (std::size_t i : ref) {
    CompassGroup g;
    g.device_id = by_id ? compass_device_id(first.recording, first.plans[i].id) : 0;
    g.plan_of.push_back(i);
    groups.push_back(g);
  }
  const std::string& p0 = first.recording.path;
  for (std::size_t r = 1; r < runs.size(); ++r) {
    const PipelineRun& run = runs[r];
    const std::vector<std::size_t> mine = mag_plans(run);
    const std::string& pr = run.recording.path;
    if (run.recording.firmware() != first.recording.firmware())
      return make_error(ErrorCode::kInvalidArgument, fmt::format("--combine: {} is a {} log and {} a {} log: not the same vehicle", pr,
                                                                 run.recording.firmware().empty() ? "?" : run.recording.firmware(), p0,
                                                                 first.recording.firmware().empty() ? "?" : first.recording.firmware()));
    if (mine.size() != ref.size())
      return make_error(ErrorCode::kInvalidArgument,
                        fmt::format("--combine: {} holds {} compass{} ({}) and {} holds {} ({}): every log must hold the same compasses", pr,
                                    mine.size(), mine.size() == 1 ? "" : "es", ids_text(run, mine), p0, ref.size(), ids_text(first, ref)));
    for (std::size_t k = 0; k < ref.size(); ++k) {
      const SensorId want = first.plans[ref[k]].id;
      auto same = [&](std::size_t i) {
        return by_id ? compass_device_id(run.recording, run.plans[i].id) == groups[k].device_id : run.plans[i].id.instance == want.instance;
      };
      auto it = std::find_if(mine.begin(), mine.end(), same);
      if (it == mine.end())
        return make_error(ErrorCode::kInvalidArgument,
                          by_id ? fmt::format("--combine: {} has no compass with device id {} ({} of {}); its compasses: {}. Logs of "
                                              "different vehicles (or with a compass replaced) cannot be combined",
                                              pr, groups[k].device_id, sensor_name(want), p0, ids_text(run, mine))
                                : fmt::format("--combine: {} has no {} ({} has); its compasses: {}", pr, sensor_name(want), p0, ids_text(run, mine)));
      groups[k].plan_of.push_back(*it);
    }
  }
  return groups;
}

}  // namespace imucal::detail

#include "sample_export.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <set>

namespace imucal::batch {

namespace {

std::string name_of(const StreamKey& k) { return std::string(to_string(static_cast<SensorKind>(k.first))) + std::to_string(k.second); }

// The calibration to undo for one stream, or why it cannot be undone. A stream that the
// firmware did not calibrate (and no --decal-params) needs nothing.
Expected<std::optional<FirmwareCalibration>> undo_for(const StreamKey& k, const StreamInfo* si, const ParamSet& params,
                                                      const SampleExportOptions& o) {
  const auto kind = static_cast<SensorKind>(k.first);
  if (o.logged || kind == SensorKind::kGyro) return std::optional<FirmwareCalibration>{};
  if (o.decal_params != nullptr) {
    auto fc = firmware_calibration(*o.decal_params, SensorId{kind, o.decal_instance});
    if (!fc) return make_error(fc.error().code, "--decal-params: " + fc.error().message);
    return std::optional<FirmwareCalibration>(*fc);
  }
  if (si == nullptr || !si->calibrated) return std::optional<FirmwareCalibration>{};
  auto fc = firmware_calibration(params, SensorId{kind, calibrated_slot(params, o.firmware, kind, si->device_id, si->source_instance)});
  if (!fc) return make_error(fc.error().code, fc.error().message);
  return std::optional<FirmwareCalibration>(*fc);
}

struct Row {
  std::int64_t t_us;
  int group;  // 0 accel, 1 gyro, 2 mag
  Vec3 v;
};

// One instance's streams merged by time (each stream keeps its own order), as imucal CSV.
std::string csv_of(std::vector<Row>& rows, const std::string& stream_suffix) {
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.t_us < b.t_us; });
  std::string csv = "t,ax,ay,az,gx,gy,gz,mx,my,mz,stream\n";
  csv.reserve(rows.size() * 90);
  for (const Row& r : rows) {
    auto cols = [&](int g) {
      return r.group == g ? fmt::format("{:.17g},{:.17g},{:.17g}", r.v.x(), r.v.y(), r.v.z()) : std::string(",,");
    };
    fmt::format_to(std::back_inserter(csv), "{:.6f},{},{},{},{}{}\n", static_cast<double>(r.t_us) * 1e-6, cols(0), cols(1), cols(2),
                   to_string(static_cast<SensorKind>(r.group)), stream_suffix);
  }
  return csv;
}

}  // namespace

std::string instance_path(const std::string& path, int instance) {
  if (instance == 0) return path;
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "." + std::to_string(instance) + p.extension().string())).string();
}

SampleExportResult export_samples(const std::map<StreamKey, std::vector<Sample>>& by_id,
                                  const std::map<StreamKey, StreamInfo>& info, const ParamSet& params,
                                  const SampleExportOptions& o) {
  SampleExportResult out;
  std::map<int, std::vector<Row>> rows;
  std::map<int, std::string> said;
  for (const auto& [k, v] : by_id) {
    const auto it = info.find(k);
    const StreamInfo* si = it == info.end() ? nullptr : &it->second;
    auto undo = undo_for(k, si, params, o);
    const std::string src = si ? si->source + (si->source_instance ? " #" + std::to_string(si->source_instance) : "") : "";
    if (!undo) {
      out.notes.push_back(fmt::format("{}{}: not exported: calibrated by the firmware and cannot be undone ({}); "
                                      "--export-samples-as logged writes it as logged",
                                      name_of(k), src.empty() ? "" : " (" + src + ")", undo.error().message));
      continue;
    }
    std::vector<Row>& r = rows[k.second];
    for (const Sample& s : v) r.push_back({s.t_us, k.first, *undo ? (*undo)->to_raw(s.value) : s.value});
    // How each stream was written; a calibrated stream written as logged says so (gyro0 from
    // PX4's sensor_combined was once listed as if raw).
    std::string how;
    if (*undo) how = "decalibrated: " + std::string(to_string((*undo)->firmware));
    else if (si && si->calibrated && !o.logged && static_cast<SensorKind>(k.first) == SensorKind::kGyro)
      how = "as logged: calibrated by the firmware, imucal does not undo gyro calibrations";
    else if (si && si->calibrated) how = "as logged, calibrated";
    std::string what = name_of(k);
    if (!src.empty() || !how.empty()) what += " (" + src + (src.empty() || how.empty() ? "" : ", ") + how + ")";
    said[k.second] += (said[k.second].empty() ? "" : "; ") + what;
  }
  if (rows.size() > 1) {  // NAME.1.csv beside NAME: never beside /dev/null or into stdout
    if (auto d = check_derivable({"--export-samples", o.path},
                                 fmt::format("the input has {} sensor instances, which go to one file each ({})", rows.size(),
                                             instance_path(o.path == "-" ? "samples.csv" : o.path, 1)));
        !d) {
      out.errors.push_back(d.error().message);
      return out;
    }
  }
  std::vector<NamedPath> ins, outs;
  for (const std::string& i : o.inputs) ins.push_back({"input", i});
  for (const auto& [inst, r] : rows) outs.push_back({"--export-samples", instance_path(o.path, inst)});
  if (auto d = check_distinct_outputs(ins, outs); !d) {
    out.errors.push_back(d.error().message);
    return out;
  }
  for (auto& [inst, r] : rows) {
    const std::string file = instance_path(o.path, inst);
    // The stream column names the instance the file holds (accel1, gyro1, mag1).
    if (auto w = write_file_atomic(file, csv_of(r, std::to_string(inst))); !w) {
      out.errors.push_back(w.error().message);
    } else {
      out.written.push_back(file + ": " + said[inst]);
    }
  }
  return out;
}

}  // namespace imucal::batch

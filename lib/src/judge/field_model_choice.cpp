// Which magnetic model a date calls for, and where the installed models are.

#include <dlfcn.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "imucal/field_model.hpp"
#include "imucal/gps_time.hpp"

namespace imucal {

namespace {

// NOAA's five-year epochs; WMM2015v2 (the 2018 update) supersedes WMM2015.
const std::vector<ModelEpoch>& wmm_epochs() {
  static const std::vector<ModelEpoch> k{
      {"wmm2010", 2010.0, 2015.0}, {"wmm2015v2", 2015.0, 2020.0}, {"wmm2020", 2020.0, 2025.0}, {"wmm2025", 2025.0, 2030.0}};
  return k;
}
const ModelEpoch kWmmHr2025{"wmmhr2025", 2025.0, 2030.0};

// Years between a date and a model's validity (0 inside it).
double years_outside(double year, const ModelEpoch& e) { return year < e.from_year ? e.from_year - year : std::max(0.0, year - e.to_year); }

bool holds(const std::string& dir, const std::string& name) {
  std::error_code ec;
  return std::filesystem::exists(dir + "/" + name + ".wmm", ec) && std::filesystem::exists(dir + "/" + name + ".wmm.cof", ec);
}

std::string find_dir(const std::vector<std::string>& dirs, const std::string& name) {
  for (const std::string& d : dirs)
    if (holds(d, name)) return d;
  return {};
}

}  // namespace

Expected<FieldModel> field_model_from_string(std::string_view name) {
  if (name == "wmm") return FieldModel::kWmm;
  if (name == "wmmhr") return FieldModel::kWmmHr;
  return make_error(ErrorCode::kInvalidArgument, "field model '" + std::string(name) +
                                                     "' is not wmm (the WMM of the date) or wmmhr (with the crustal field, 2025-2030)");
}

const char* to_string(FieldModel model) { return model == FieldModel::kWmmHr ? "wmmhr" : "wmm"; }

ModelEpoch model_for_year(double year, FieldModel model) {
  if (model == FieldModel::kWmmHr && years_outside(year, kWmmHr2025) == 0) return kWmmHr2025;
  const auto& e = wmm_epochs();
  for (const ModelEpoch& m : e)
    if (year >= m.from_year && year < m.to_year) return m;
  return year < e.front().from_year ? e.front() : e.back();  // 2030.0 itself is still wmm2025's
}

std::vector<std::string> magnetic_model_dirs() {
  std::vector<std::string> dirs;
  if (const char* e = std::getenv("IMUCAL_MAGNETIC_PATH"); e != nullptr && *e) {
    std::stringstream ss(e);
    for (std::string d; std::getline(ss, d, ':');)
      if (!d.empty()) dirs.push_back(d);
    return dirs;
  }
  // Installed: relative to this library (<prefix>/lib/libimucal.so -> <prefix>/share/imucal/magnetic),
  // so a prefix that was moved or unpacked elsewhere still finds its data.
  std::error_code ec;
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&magnetic_model_dirs), &info) != 0 && info.dli_fname != nullptr) {
    const auto lib = std::filesystem::canonical(info.dli_fname, ec);
    const auto share = lib.parent_path().parent_path() / "share" / "imucal" / "magnetic";
    if (!ec && std::filesystem::is_directory(share, ec)) dirs.push_back(share.string());
  }
#ifdef IMUCAL_BUILD_MAGNETIC_DIR
  if (std::filesystem::is_directory(IMUCAL_BUILD_MAGNETIC_DIR, ec)) dirs.push_back(IMUCAL_BUILD_MAGNETIC_DIR);
#endif
#ifdef IMUCAL_SOURCE_MAGNETIC_DIR
  if (std::filesystem::is_directory(IMUCAL_SOURCE_MAGNETIC_DIR, ec)) dirs.push_back(IMUCAL_SOURCE_MAGNETIC_DIR);
#endif
#ifdef IMUCAL_INSTALL_MAGNETIC_DIR
  dirs.push_back(IMUCAL_INSTALL_MAGNETIC_DIR);
#endif
  if (dirs.empty()) dirs.push_back("data/magnetic");
  return dirs;
}

std::string default_magnetic_dir() {
  const auto dirs = magnetic_model_dirs();
  const std::string d = find_dir(dirs, "wmm2025");
  return d.empty() ? dirs.front() : d;
}

Expected<ModelChoice> choose_field_model(double year_in, FieldModel model, const std::string& dir) {
  const double year = year_in == 0 ? year_now() : year_in;
  const std::vector<std::string> dirs = dir.empty() ? magnetic_model_dirs() : std::vector<std::string>{dir};
  ModelChoice c;
  c.epoch = model_for_year(year, model);
  const std::string date = date_of_year(year);
  if (model == FieldModel::kWmmHr && c.epoch.name != kWmmHr2025.name)
    c.warnings.push_back(fmt::format("wmmhr2025 covers 2025.0-2030.0 only: {}, without the crustal field, is used for {}",
                                     c.epoch.name, date));
  if (c.dir = find_dir(dirs, c.epoch.name); !c.dir.empty()) return c;
  // Not installed: the installed WMM nearest in time to the date.
  std::vector<ModelEpoch> others = wmm_epochs();
  std::stable_sort(others.begin(), others.end(),
                   [&](const ModelEpoch& a, const ModelEpoch& b) { return years_outside(year, a) < years_outside(year, b); });
  const std::string wanted = c.epoch.name;
  for (const ModelEpoch& e : others) {
    if (e.name == wanted || (c.dir = find_dir(dirs, e.name)).empty()) continue;
    c.epoch = e;
    c.warnings.push_back(fmt::format(
        "{} (the model for {}) is not installed: imucal converts it at build time from ../shared/data/wmm beside the "
        "source, which was absent (or put {}.wmm and {}.wmm.cof in $IMUCAL_MAGNETIC_PATH); {} is used instead",
        wanted, date, wanted, wanted, e.name));
    return c;
  }
  std::string where;
  for (const std::string& d : dirs) where += (where.empty() ? "" : ", ") + d;
  return make_error(ErrorCode::kNotFound, fmt::format("magnetic model {}.wmm not found in {} (set IMUCAL_MAGNETIC_PATH to the "
                                                      "folder that holds it)", wanted, where));
}

}  // namespace imucal

// imucal-batch: calibrates accelerometers and magnetometers from recorded files.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <set>
#include <thread>

#include "../common/option_range.hpp"
#include "batch_job.hpp"

namespace fs = std::filesystem;
using namespace imucal;

namespace {

constexpr const char* kExamples = R"(
Examples:
  imucal-batch recording.csv                      accel (still poses) and mag (tumble) from CSV
  imucal-batch --gravity 9.8 --solver course_lm AccRaw.mat
                                                  the course's basic experiment, course numbers
  imucal-batch --gravity 1 AccRaw.mat             the analysis experiment (K/9.8, same b)
  imucal-batch --sensors mag --decal-params px4.params e3_m_A.bin
                                                  undo PX4's calibration, then fit the magnetometer
  imucal-batch --accel-model misalign --gyro-file xsens_gyro.mat xsens_acc.mat
                                                  imu_tk's Xsens recording in raw counts
  imucal-batch --out results/ --jobs 2 logs/*.csv many files, one <stem>.json each

Exit status: 0 every input calibrated, 1 some input or sensor failed (the others are
still processed and written), 2 usage error.
)";

Expected<double> mag_unit_factor(const std::string& u) {
  if (u == "gauss" || u == "G") return 1.0;
  if (u == "mG" || u == "mgauss") return 1e-3;
  if (u == "uT") return 1e-2;
  if (u == "nT") return 1e-5;
  return make_error(ErrorCode::kInvalidArgument, "unknown --mag-unit '" + u + "' (use gauss, mG, uT or nT)");
}

Expected<InitialGuess> initial_from(const std::string& s) {
  if (s == "auto") return InitialGuess::kAuto;
  if (s == "data") return InitialGuess::kData;
  if (s == "course") return InitialGuess::kCourse;
  return make_error(ErrorCode::kInvalidArgument, "unknown --initial '" + s + "' (use auto, data or course)");
}

int usage_error(const std::string& msg) {
  std::cerr << "imucal-batch: " << msg << "\n(see imucal-batch --help)\n";
  return 2;
}

struct FilePlan {
  std::vector<NamedPath> inputs, outputs;
};

// Every file the run reads and every one it writes, the derived ones too (exports, report pages).
FilePlan plan_files(const Registry& registry, const std::vector<std::string>& inputs, const std::vector<std::string>& out_paths,
                    const std::string& out_role, const std::string& decal_file, const std::string& report,
                    const batch::JobOptions& jo) {
  FilePlan f;
  for (const auto& in : inputs) f.inputs.push_back({"input", in});
  if (!jo.gyro_file.empty()) f.inputs.push_back({"--gyro-file", jo.gyro_file});
  if (!decal_file.empty()) f.inputs.push_back({"--decal-params", decal_file});
  for (const auto& o : out_paths)
    if (!o.empty()) f.outputs.push_back({out_role, o});
  if (!report.empty()) f.outputs.push_back({"--report", report});
  if (!jo.export_samples.empty()) f.outputs.push_back({"--export-samples", jo.export_samples});
  for (const auto& in : inputs) {
    const std::string stem = fs::path(in).stem().string();
    if (!report.empty() && inputs.size() > 1)
      f.outputs.push_back({"--report page", (fs::path(report).parent_path() / (stem + ".html")).string()});
    if (jo.list_only || !jo.export_samples.empty()) continue;
    for (const auto& e : jo.exports)
      if (auto ex = registry.exporter(e))
        f.outputs.push_back({"--export " + e, (fs::path(jo.export_dir.empty() ? "." : jo.export_dir) / (stem + (*ex)->file_extension())).string()});
  }
  return f;
}

// Before any work: no output overwrites an input or another output, and each can be written.
int check_files(const FilePlan& plan) {
  if (auto d = check_distinct_outputs(plan.inputs, plan.outputs); !d) return usage_error(d.error().message);
  for (const NamedPath& o : plan.outputs)
    if (auto w = check_writable(o.path); !w) return usage_error(o.role + ": " + w.error().message);
  return 0;
}

// The built-in readers, as --help and --format name them.
std::string reader_list() {
  std::string out;
  for (const std::string& n : Registry::with_builtins().reader_names()) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string readers = reader_list();
  CLI::App app{"imucal-batch: calibrate accelerometers and magnetometers from recorded files\n"
               "(PX4 ULog, ArduPilot DataFlash, MAVLink tlog, CSV, MATLAB PSP binary logger, MATLAB .mat, imu_tk text;\n"
               "format detected from content)"};
  app.footer(kExamples);
  std::vector<std::string> inputs;
  std::string sensors_s, accel_model = "diag_k", mag_model = "ellipsoid", solver = "ceres_lm", robust = "none";
  std::string out_dir, json_file, mag_unit = "gauss", channels, var, format, decal_file, gyro_file, initial = "auto";
  double gravity = kStandardGravity_mps2, field_gauss = 0, robust_scale = 0, period_s = 0, min_hold_s = 1.0,
         window_s = 1.0;
  int jobs = 1, decal_instance = 0, decal_sysid = -1, max_iter = 200;
  bool quiet = false, verbose = false, show_version = false, project = false;
  std::optional<double> lat, lon;
  double alt_m = 0;
  std::string date, field_query;
  std::vector<std::string> exports;
  app.add_option("FILE", inputs, "input files");
  app.add_option("--sensors", sensors_s, "sensors to calibrate: accel, mag or accel,mag (default: all found)");
  app.add_option("--accel-model", accel_model, "accelerometer model: diag_k (course, default), misalign");
  app.add_option("--mag-model", mag_model, "magnetometer model: ellipsoid (default), diag_k, misalign");
  app.add_option("--solver", solver, "ceres_lm (default), ellipsoid_lsq, course_lm");
  app.add_option("--robust", robust, "robust loss: none (default), huber, cauchy");
  app.add_option("--robust-scale", robust_scale, "robust loss scale in weighted-residual units (0 = auto)");
  app.add_option("--gravity", gravity, "accelerometer target, m/s^2 (default 9.80665; the course uses 9.8)");
  app.add_option("--field-gauss", field_gauss, "magnetometer target, gauss (default: normalise to 1)");
  app.add_option("--mag-unit", mag_unit, "unit of magnetometer input: gauss (default), mG, uT, nT");
  app.add_option("--channels", channels, "channel map for PSP files, e.g. ax,ay,az,fx,fy,fz (- ignores)");
  app.add_option("--var", var, "variable to read from a .mat file");
  app.add_option("--format", format, "force a reader: " + readers + " (default: detected from content)");
  app.add_option("--period", period_s, "sample period of inputs without time (PSP V01), s");
  app.add_option("--gyro-file", gyro_file, "gyro samples of the same recording (imu_tk pair), helps hold detection");
  app.add_option("--decal-params", decal_file, "undo the autopilot's calibration given by this .params/.param file");
  app.add_option("--decal-instance", decal_instance, "sensor instance whose parameters --decal-params uses (default 0)");
  app.add_option("--decal-sysid", decal_sysid, "vehicle whose values --decal-params uses, for a QGroundControl file of several");
  app.add_option("--initial", initial, "initial guess: auto (default), data, course");
  app.add_option("--max-iterations", max_iter, "solver iteration limit (default 200)");
  app.add_option("--min-hold", min_hold_s, "shortest still hold that becomes a feature point, s (default 1)");
  app.add_option("--window", window_s, "still-detection window, s (default 1)");
  app.add_option("--lat", lat, "latitude of the calibration site, deg: WMM field and local gravity as targets");
  app.add_option("--lon", lon, "longitude of the calibration site, deg");
  app.add_option("--alt-m", alt_m, "height above the WGS84 ellipsoid, m (default 0)");
  app.add_option("--date", date, "date of the recording, YYYY-MM-DD (default today)");
  app.add_option("--field", field_query, "print the expected field and gravity at LAT,LON[,ALT_M[,DATE]] and exit");
  // One value per --export, or a comma list: "--export px4 ardupilot" read ardupilot as an input.
  app.add_option("--export", exports,
                 "also write firmware parameters: px4 (<stem>.params), ardupilot (<stem>.param); both: --export px4,ardupilot")
      ->allow_extra_args(false)
      ->delimiter(',')
      ->type_name("FIRMWARE[,FIRMWARE]");
  bool list = false;
  std::vector<std::string> plugins;
  app.add_option("--plugin", plugins, "load a plugin module (models, solvers, readers, exporters); also $IMUCAL_PLUGIN_PATH")
      ->allow_extra_args(false);
  int sysid = -1, compid = -1;
  app.add_option("--sysid", sysid, "tlog: only frames from this MAVLink system id");
  app.add_option("--compid", compid, "tlog: only frames from this MAVLink component id");
  std::string report;
  app.add_option("--report", report, "write a self-contained HTML report (several inputs: one page each plus this summary)");
  std::string export_samples;
  app.add_flag("--list", list, "print what each file holds (streams, rates, raw or calibrated) without calibrating");
  app.add_option("--export-samples", export_samples,
                 "write the raw samples as imucal CSV and exit (single input): the firmware's calibration undone, instance n "
                 "of each sensor in FILE.n.csv (0 in FILE)");
  std::string export_as = "raw";
  app.add_option("--export-samples-as", export_as, "raw (default: decalibrated) or logged (the values as the log holds them)")
      ->check(CLI::IsMember({"raw", "logged"}));
  app.add_flag("--project", project, "let --export drop what the firmware cannot store (reports the error)");
  app.add_option("--out", out_dir, "write <input-stem>.json for each input into this folder");
  app.add_option("--json", json_file, "write the JSON result of a single input to this file");
  app.add_option("-j,--jobs", jobs, "files processed in parallel (default 1)");
  app.add_flag("-q,--quiet", quiet, "print only failures");
  app.add_flag("-v,--verbose", verbose, "print solver details, every feature point, every hold found or refused and every warning");
  app.add_flag("--version", show_version, "print the version and exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }
  if (show_version) {
    std::cout << "imucal-batch " << version() << "\nmagnetic models: " << default_magnetic_dir() << "\n";
    return 0;
  }
  if (!field_query.empty()) {
    // imucal-batch --field LAT,LON[,ALT_M[,DATE]]
    std::vector<std::string> f;
    std::stringstream ss(field_query);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (f.size() < 2 || f.size() > 4) return usage_error("--field takes LAT,LON[,ALT_M[,DATE]]");
    GeoPosition p;
    try {
      p.lat_deg = std::stod(f[0]);
      p.lon_deg = std::stod(f[1]);
      if (f.size() > 2) p.alt_m = std::stod(f[2]);
    } catch (const std::exception&) {
      return usage_error("--field " + field_query + ": LAT, LON and ALT_M must be numbers");
    }
    if (f.size() > 3) {
      auto y = parse_year(f[3]);
      if (!y) return usage_error(y.error().message);
      p.year = *y;
    }
    p.source = "user";
    auto ef = expected_field(p);
    if (!ef) return usage_error(ef.error().message);
    for (const auto& w : ef->warnings) std::cerr << "imucal-batch: warning: " << w << "\n";
    if (!json_file.empty()) {
      if (auto c = check_writable(json_file); !c) return usage_error("--json: " + c.error().message);
      if (auto w = write_file_atomic(json_file, field_to_json(*ef, p)); !w) {
        std::cerr << "imucal-batch: " << w.error().message << "\n";
        return 1;
      }
    }
    (json_file == "-" ? std::cerr : std::cout) << fmt::format("{} at {:.6f}, {:.6f}, {:.1f} m on {}:\n  F {:.1f} nT  H {:.1f} nT  X {:.1f} nT  Y {:.1f} nT  Z {:.1f} nT\n"
                             "  I {:.3f} deg  D {:.3f} deg\n  normal gravity {:.6f} m/s^2\n",
                             ef->model, p.lat_deg, p.lon_deg, p.alt_m, ef->date, ef->F_nT, ef->H_nT, ef->X_nT, ef->Y_nT,
                             ef->Z_nT, ef->I_deg, ef->D_deg, ef->g_mps2);
    return 0;
  }
  if (inputs.empty()) return usage_error("no input files given");
  const std::string range = cli::first_out_of_range({
      // Targets a sensor on Earth can have: 1 is the course's analysis experiment (K/9.8), Earth's
      // gravity is 9.78-9.83 m/s^2 and its field 0.2-0.7 gauss (1e6 gave an RMS of 1066 m/s^2 "PX4 would accept").
      {"--gravity", gravity, 1, 30, false, true, " m/s^2 (1 for the course's analysis experiment, Earth's is 9.78-9.83)"},
      {"--field-gauss", field_gauss, 0.1, 1, false, app.count("--field-gauss") > 0, " gauss (Earth's field is 0.2-0.7)"},
      {"--robust-scale", robust_scale, 0, 1e6},
      {"--period", period_s, 0, 3600},
      {"--min-hold", min_hold_s, 0, 3600},
      {"--window", window_s, 0.05, 3600, false, true, " s (a variance needs several samples)"},
      {"--max-iterations", static_cast<double>(max_iter), 1, 1e6},
      {"--jobs", static_cast<double>(jobs), 1, 1024},
      {"--decal-instance", static_cast<double>(decal_instance), 0, 9, false, true, " (the sensor slot, e.g. CAL_ACC0_*)"},
      {"--decal-sysid", static_cast<double>(decal_sysid), 1, 255, false, app.count("--decal-sysid") > 0, " (a MAVLink system id)"},
      {"--sysid", static_cast<double>(sysid), -1, 255, false, app.count("--sysid") > 0},
      {"--compid", static_cast<double>(compid), -1, 255, false, app.count("--compid") > 0},
  });
  if (!range.empty()) return usage_error(range);
  if (app.count("--decal-instance") > 0 && decal_file.empty()) return usage_error("--decal-instance goes with --decal-params");
  if (app.count("--decal-sysid") > 0 && decal_file.empty()) return usage_error("--decal-sysid goes with --decal-params");
  if (app.count("--alt-m") > 0 && !lat) return usage_error("--alt-m goes with --lat and --lon (a log's GPS gives its own height)");
  if (!json_file.empty() && inputs.size() != 1) return usage_error("--json takes a single input; use --out DIR for several");
  if (jobs < 1) return usage_error("--jobs must be at least 1");

  Registry loading = Registry::with_builtins();
  if (auto r = loading.load_plugins_from_env(); !r) return usage_error(r.error().message);
  for (const auto& p : plugins)
    if (auto r = loading.load_plugin(p); !r) return usage_error(r.error().message);
  const Registry registry = std::move(loading);
  batch::JobOptions jo;
  jo.verbose = verbose;
  if (!sensors_s.empty()) {
    std::stringstream ss(sensors_s);
    std::string s;
    while (std::getline(ss, s, ',')) {
      auto k = sensor_kind_from_string(s);
      if (!k || *k == SensorKind::kGyro) return usage_error("--sensors takes accel and/or mag, not '" + s + "'");
      jo.sensors.push_back(*k);
    }
  }
  for (const auto& m : {accel_model, mag_model})
    if (auto r = registry.model(m); !r) return usage_error(r.error().message);
  if (auto r = registry.solver(solver); !r) return usage_error(r.error().message);
  auto loss = robust_loss_from_string(robust);
  if (!loss) return usage_error(loss.error().message);
  auto unit = mag_unit_factor(mag_unit);
  if (!unit) return usage_error(unit.error().message);
  auto init = initial_from(initial);
  if (!init) return usage_error(init.error().message);
  if (!format.empty())
    if (auto r = registry.reader(format); !r) return usage_error(r.error().message);
  if (!channels.empty()) {
    auto c = parse_channel_map(channels);
    if (!c) return usage_error(c.error().message);
    jo.reader.channels = *c;
  }
  if (!decal_file.empty()) {
    auto p = load_decal_params(decal_file, decal_sysid);
    if (!p) return usage_error("--decal-params: " + p.error().message);
    jo.decal_params = *p;
  }
  jo.decal_instance = decal_instance;
  if (lat.has_value() != lon.has_value()) return usage_error("--lat and --lon go together");
  if (lat) {
    GeoPosition p;
    p.lat_deg = *lat;
    p.lon_deg = *lon;
    p.alt_m = alt_m;
    p.source = "user";
    if (!date.empty()) {
      auto y = parse_year(date);
      if (!y) return usage_error(y.error().message);
      p.year = *y;
    }
    // Validate once here so that a bad position is a usage error, not a per-file failure.
    auto ef = expected_field(p);
    if (!ef) return usage_error(ef.error().message);
    jo.position = p;
  } else if (!date.empty()) {
    auto y = parse_year(date);  // for a position the log's GPS gives
    if (!y) return usage_error(y.error().message);
    jo.position_year = *y;
  }
  jo.gravity_given = app.count("--gravity") > 0;
  jo.field_given = app.count("--field-gauss") > 0;
  for (const auto& e : exports)
    if (auto r = registry.exporter(e); !r || e == "json") return usage_error("--export takes px4 or ardupilot, not '" + e + "'");
  jo.exports = exports;
  jo.list_only = list;
  jo.reader.mavlink_sysid = sysid;
  jo.reader.mavlink_compid = compid;
  jo.plots = !report.empty();
  jo.export_samples = export_samples;
  jo.export_logged = export_as == "logged";
  if (app.count("--export-samples-as") > 0 && export_samples.empty()) return usage_error("--export-samples-as goes with --export-samples");
  // --list and --export-samples do not calibrate: what needs a calibration would do nothing.
  if ((list || !export_samples.empty()) && (!exports.empty() || !report.empty()))
    return usage_error(std::string(list ? "--list" : "--export-samples") + " does not calibrate: --export and --report need a calibration");
  if (!export_samples.empty() && inputs.size() != 1) return usage_error("--export-samples takes a single input");
  jo.export_options.allow_projection = project;
  jo.export_dir = !out_dir.empty() ? out_dir : !json_file.empty() ? fs::path(json_file).parent_path().string() : ".";
  jo.reader.mag_to_gauss = *unit;
  jo.reader.mat_variable = var;
  jo.reader.assumed_period_s = period_s;
  jo.reader.threads = jobs > 1 ? 1 : 0;
  jo.format = format;
  jo.gyro_file = gyro_file;
  SolverOptions so;
  so.robust = *loss;
  so.robust_scale = robust_scale;
  so.max_iterations = max_iter;
  so.threads = jobs > 1 ? 1 : std::max(1u, std::thread::hardware_concurrency());
  jo.accel.model = accel_model;
  jo.accel.solver = solver;
  jo.accel.gravity_mps2 = gravity;
  jo.accel.initial = *init;
  jo.accel.solver_options = so;
  jo.accel.static_options.min_hold_s = min_hold_s;
  jo.accel.static_options.window_s = window_s;
  jo.mag.model = mag_model;
  jo.mag.solver = solver;
  jo.mag.initial = *init;
  jo.mag.solver_options = so;
  if (app.count("--field-gauss") > 0) jo.mag.field_gauss = field_gauss;
  std::string why;
  if (!jo.accel.is_valid(&why) || !jo.mag.is_valid(&why) || !jo.reader.is_valid(&why)) return usage_error(why);

  // Output names must not collide.
  if (out_dir == "-") return usage_error("--out takes a folder; --json - writes the JSON of one input to standard output");
  std::vector<std::string> out_paths(inputs.size());
  if (!out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) return usage_error("--out " + out_dir + ": " + ec.message());
    std::set<std::string> seen;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      out_paths[i] = (fs::path(out_dir) / (fs::path(inputs[i]).stem().string() + ".json")).string();
      if (!seen.insert(out_paths[i]).second)
        return usage_error("two inputs would both write " + out_paths[i] + "; rename one or run them separately");
    }
  } else if (!json_file.empty()) {
    out_paths[0] = json_file;
  }
  if (report == "-" && inputs.size() != 1) return usage_error("--report - takes a single input (several write one page each)");
  const FilePlan plan = plan_files(registry, inputs, out_paths, out_dir.empty() ? "--json" : "--out", decal_file, report, jo);
  if (int rc = check_files(plan); rc != 0) return rc;
  // With an output on stdout the tables go to stderr, so that stdout holds the file alone.
  bool any_stdout = false;
  for (const NamedPath& o : plan.outputs) any_stdout = any_stdout || o.path == "-";
  std::ostream& text_out = any_stdout ? std::cerr : std::cout;

  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::vector<batch::JobResult> results(inputs.size());
  std::vector<char> done(inputs.size(), 0);
  std::atomic<std::size_t> next{0}, finished{0};
  std::mutex out_mu;
  std::size_t printed = 0;
  bool any_failed = false;
  auto flush_in_order = [&] {
    // Print tables in input order as soon as the earlier ones are done.
    while (printed < inputs.size() && done[printed]) {
      const batch::JobResult& jr = results[printed];
      if (tty && !quiet) std::cerr << "\r\033[K";
      if (!jr.fatal.empty()) {
        text_out << inputs[printed] << ": FAILED: " << jr.fatal << "\n";
      } else if (!quiet || !jr.ok()) {
        text_out << jr.text;
      }
      text_out.flush();
      ++printed;
    }
  };
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next++;
      if (i >= inputs.size()) return;
      auto status = [&](const std::string& stage) {
        if (quiet) return;
        std::lock_guard<std::mutex> lk(out_mu);
        if (tty) {
          // A bar over the inputs, and the stage of this one (a long input shows its progress).
          const std::size_t f = finished.load();
          const int width = 30, filled = static_cast<int>(width * f / inputs.size());
          std::cerr << fmt::format("\r\033[K[{}{}] {}/{} {}: {}", std::string(filled, '#'),
                                   std::string(width - filled, '.'), f, inputs.size(), inputs[i], stage);
        } else if (stage.rfind("reading", 0) == 0) {
          std::cerr << fmt::format("imucal-batch: [{}/{}] {}\n", i + 1, inputs.size(), inputs[i]);
        }
        std::cerr.flush();
      };
      batch::JobResult jr = batch::run_job(registry, inputs[i], jo, status);
      if (jr.fatal.empty() && !out_paths[i].empty()) {
        bool replaced = false;
        auto w = write_file_atomic(out_paths[i], jr.listed ? jr.list_json : to_json(jr.result, 2, &replaced));
        if (!w) jr.fatal = w.error().message;
        if (replaced) jr.text += std::string("  warning: ") + kUtf8ReplacedWarning + " (" + out_paths[i] + ")\n";
      }
      std::lock_guard<std::mutex> lk(out_mu);
      any_failed = any_failed || !jr.ok();
      results[i] = std::move(jr);
      done[i] = 1;
      ++finished;
      flush_in_order();
    }
  };
  std::vector<std::thread> pool;
  for (int k = 0; k < std::min<int>(jobs, static_cast<int>(inputs.size())); ++k) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (tty && !quiet) std::cerr << "\r\033[K";
  if (!report.empty()) {
    std::vector<InputResult> rs;
    std::vector<std::string> links;
    const fs::path rp(report);
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      if (!results[i].fatal.empty()) {
        InputResult fr;
        fr.input = inputs[i];
        fr.failures.push_back({SensorId{}, Error{ErrorCode::kIo, results[i].fatal}});
        rs.push_back(fr);
        links.push_back("");
        continue;
      }
      rs.push_back(results[i].result);
      if (inputs.size() == 1) continue;
      const fs::path page = rp.parent_path() / (fs::path(inputs[i]).stem().string() + ".html");
      if (auto w = write_file_atomic(page.string(), html_report(results[i].result)); !w) {
        std::cerr << "imucal-batch: " << w.error().message << "\n";
        any_failed = true;
      }
      links.push_back(page.filename().string());
    }
    const std::string text = inputs.size() == 1 ? html_report(rs[0]) : html_summary(rs, links);
    if (auto w = write_file_atomic(report, text); !w) {
      std::cerr << "imucal-batch: " << w.error().message << "\n";
      any_failed = true;
    } else if (!quiet) {
      std::cerr << "imucal-batch: report written to " << report << "\n";
    }
  }
  if (!quiet) {
    std::size_t ok = 0;
    for (const auto& r : results) ok += r.ok() ? 1 : 0;
    // What the run did: --list lists, --export-samples exports, otherwise calibrates.
    const char* did = list ? "listed" : !export_samples.empty() ? "exported" : "calibrated";
    std::cerr << fmt::format("imucal-batch: {} of {} input{} {}\n", ok, inputs.size(), inputs.size() == 1 ? "" : "s", did);
  }
  return any_failed ? 1 : 0;
}

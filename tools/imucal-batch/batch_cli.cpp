// imucal-batch's command line: options declared, checked and turned into the job.

#include "batch_cli.hpp"

#include <algorithm>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>
#include <set>
#include <sstream>
#include <thread>

#include "../common/option_range.hpp"

namespace fs = std::filesystem;

namespace imucal::batch {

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
  imucal-batch --combine --sensors mag --export ardupilot flight1.bin flight2.bin flight3.bin
                                                  one compass fit from three flights of one vehicle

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

Error bad(const std::string& why) { return Error{ErrorCode::kInvalidArgument, why}; }

// Ranges and combinations of the options, before anything is loaded.
Expected<void> check_ranges(const CliArgs& a, const CLI::App& app) {
  if (a.inputs.empty()) return bad("no input files given");
  const std::string range = cli::first_out_of_range({
      // Targets a sensor on Earth can have: 1 is the course's analysis experiment (K/9.8), Earth's
      // gravity is 9.78-9.83 m/s^2 and its field 0.2-0.7 gauss (1e6 gave an RMS of 1066 m/s^2 "PX4 would accept").
      {"--gravity", a.gravity, 1, 30, false, true, " m/s^2 (1 for the course's analysis experiment, Earth's is 9.78-9.83)"},
      {"--field-gauss", a.field_gauss, 0.1, 1, false, app.count("--field-gauss") > 0, " gauss (Earth's field is 0.2-0.7)"},
      {"--robust-scale", a.robust_scale, 0, 1e6},
      {"--period", a.period_s, 0, 3600},
      {"--min-hold", a.min_hold_s, 0, 3600},
      {"--window", a.window_s, 0.05, 3600, false, true, " s (a variance needs several samples)"},
      {"--max-iterations", static_cast<double>(a.max_iter), 1, 1e6},
      {"--jobs", static_cast<double>(a.jobs), 1, 1024},
      {"--decal-instance", static_cast<double>(a.decal_instance), 0, 9, false, true, " (the sensor slot, e.g. CAL_ACC0_*)"},
      {"--decal-sysid", static_cast<double>(a.decal_sysid), 1, 255, false, app.count("--decal-sysid") > 0, " (a MAVLink system id)"},
      {"--sysid", static_cast<double>(a.sysid), -1, 255, false, app.count("--sysid") > 0},
      {"--compid", static_cast<double>(a.compid), -1, 255, false, app.count("--compid") > 0},
  });
  if (!range.empty()) return bad(range);
  if (app.count("--decal-instance") > 0 && a.decal_file.empty()) return bad("--decal-instance goes with --decal-params");
  if (app.count("--decal-sysid") > 0 && a.decal_file.empty()) return bad("--decal-sysid goes with --decal-params");
  if (app.count("--alt-m") > 0 && !a.lat) return bad("--alt-m goes with --lat and --lon (a log's GPS gives its own height)");
  if (a.combine && a.inputs.size() < 2) return bad("--combine joins several logs of one vehicle into one fit: give two or more");
  if (a.combine && (a.list || !a.export_samples.empty()))
    return bad(std::string("--combine calibrates several logs together; ") + (a.list ? "--list" : "--export-samples") + " reads each on its own: drop one");
  if (!a.json_file.empty() && a.inputs.size() != 1 && !a.combine) return bad("--json takes a single input (or --combine); use --out DIR for several");
  if (a.jobs < 1) return bad("--jobs must be at least 1");
  return {};
}

// Names the registry must know, the sensors, the reader's and the position's options.
Expected<void> names_and_position(const CliArgs& a, const Registry& registry, JobOptions& jo) {
  if (!a.sensors.empty()) {
    std::stringstream ss(a.sensors);
    std::string s;
    while (std::getline(ss, s, ',')) {
      auto k = sensor_kind_from_string(s);
      if (!k) return bad("--sensors takes accel, mag and/or gyro, not '" + s + "'");
      jo.sensors.push_back(*k);
    }
  }
  for (const auto& m : {a.accel_model, a.mag_model})
    if (auto r = registry.model(m); !r) return bad(r.error().message);
  if (auto r = registry.solver(a.solver); !r) return bad(r.error().message);
  auto loss = robust_loss_from_string(a.robust);
  if (!loss) return bad(loss.error().message);
  auto unit = mag_unit_factor(a.mag_unit);
  if (!unit) return bad(unit.error().message);
  auto init = initial_from(a.initial);
  if (!init) return bad(init.error().message);
  jo.reader.mag_to_gauss = *unit;
  jo.accel.initial = jo.mag.initial = *init;
  jo.accel.solver_options.robust = *loss;
  if (!a.format.empty())
    if (auto r = registry.reader(a.format); !r) return bad(r.error().message);
  if (!a.channels.empty()) {
    auto c = parse_channel_map(a.channels);
    if (!c) return bad(c.error().message);
    jo.reader.channels = *c;
  }
  if (!a.decal_file.empty()) {
    auto p = load_decal_params(a.decal_file, a.decal_sysid);
    if (!p) return bad("--decal-params: " + p.error().message);
    jo.decal_params = *p;
  }
  jo.decal_instance = a.decal_instance;
  auto fm = field_model_from_string(a.field_model);
  if (!fm) return bad("--field-model: " + fm.error().message);
  jo.field_model = *fm;
  if (a.lat.has_value() != a.lon.has_value()) return bad("--lat and --lon go together");
  if (a.lat) {
    GeoPosition p;
    p.lat_deg = *a.lat;
    p.lon_deg = *a.lon;
    p.alt_m = a.alt_m;
    p.source = "user";
    if (!a.date.empty()) {
      auto y = parse_model_date(a.date);
      if (!y) return bad(y.error().message);
      p.year = *y;
    }
    // Validate once here so that a bad position is a usage error, not a per-file failure.
    auto ef = expected_field(p, jo.field_model);
    if (!ef) return bad(ef.error().message);
    jo.position = p;
  } else if (!a.date.empty()) {
    auto y = parse_model_date(a.date);  // for a position the log's GPS gives
    if (!y) return bad(y.error().message);
    jo.position_year = *y;
  }
  return {};
}

}  // namespace

int usage_error(const std::string& msg) {
  std::cerr << "imucal-batch: " << msg << "\n(see imucal-batch --help)\n";
  return 2;
}

void declare_options(CLI::App& app, CliArgs& a, const std::string& readers) {
  app.footer(kExamples);
  app.add_option("FILE", a.inputs, "input files");
  app.add_option("--sensors", a.sensors, "sensors to calibrate: accel, mag, gyro, comma-separated (default: every accel and mag found; gyro only when named)");
  app.add_option("--accel-model", a.accel_model, "accelerometer model: diag_k (course, default), misalign");
  app.add_option("--mag-model", a.mag_model, "magnetometer model: ellipsoid (default), diag_k, misalign");
  app.add_option("--solver", a.solver, "ceres_lm (default), ellipsoid_lsq, course_lm");
  app.add_option("--robust", a.robust, "robust loss: none (default), huber, cauchy");
  app.add_option("--robust-scale", a.robust_scale, "robust loss scale in weighted-residual units (0 = auto)");
  app.add_option("--gravity", a.gravity, "accelerometer target, m/s^2 (default 9.80665; the course uses 9.8)");
  app.add_option("--field-gauss", a.field_gauss, "magnetometer target, gauss (default: normalise to 1)");
  app.add_option("--mag-unit", a.mag_unit, "unit of magnetometer input: gauss (default), mG, uT, nT");
  app.add_option("--channels", a.channels, "channel map for PSP files, e.g. ax,ay,az,fx,fy,fz (- ignores)");
  app.add_option("--var", a.var, "variable to read from a .mat file");
  app.add_option("--format", a.format, "force a reader: " + readers + " (default: detected from content)");
  app.add_option("--period", a.period_s, "sample period of inputs without time (PSP V01), s");
  app.add_option("--gyro-file", a.gyro_file, "gyro samples of the same recording (imu_tk pair), helps hold detection");
  app.add_option("--decal-params", a.decal_file, "undo the autopilot's calibration given by this .params/.param file");
  app.add_option("--decal-instance", a.decal_instance, "sensor instance whose parameters --decal-params uses (default 0)");
  app.add_option("--decal-sysid", a.decal_sysid, "vehicle whose values --decal-params uses, for a QGroundControl file of several");
  app.add_option("--initial", a.initial, "initial guess: auto (default), data, course");
  app.add_option("--max-iterations", a.max_iter, "solver iteration limit (default 200)");
  app.add_option("--min-hold", a.min_hold_s, "shortest still hold that becomes a feature point, s (default 1)");
  app.add_option("--window", a.window_s, "still-detection window, s (default 1)");
  app.add_option("--lat", a.lat, "latitude of the calibration site, deg: WMM field and local gravity as targets");
  app.add_option("--lon", a.lon, "longitude of the calibration site, deg");
  app.add_option("--alt-m", a.alt_m, "height above the WGS84 ellipsoid, m (default 0)");
  app.add_option("--date", a.date, "date of the recording, YYYY-MM-DD (default: the log's GPS time, else today); picks the WMM epoch");
  app.add_option("--field-model", a.field_model, "wmm (default: the WMM epoch of the date, 2010-2030) or wmmhr (with the crustal field, 2025-2030)")
      ->check(CLI::IsMember({"wmm", "wmmhr"}));
  app.add_option("--field", a.field_query, "print the expected field and gravity at LAT,LON[,ALT_M[,DATE]] and exit");
  // One value per --export, or a comma list: "--export px4 ardupilot" read ardupilot as an input.
  app.add_option("--export", a.exports,
                 "also write firmware parameters: px4 (<stem>.params), ardupilot (<stem>.param); both: --export px4,ardupilot")
      ->allow_extra_args(false)
      ->delimiter(',')
      ->type_name("FIRMWARE[,FIRMWARE]");
  app.add_option("--plugin", a.plugins, "load a plugin module (models, solvers, readers, exporters); also $IMUCAL_PLUGIN_PATH")
      ->allow_extra_args(false);
  app.add_option("--sysid", a.sysid, "tlog: only frames from this MAVLink system id");
  app.add_option("--compid", a.compid, "tlog: only frames from this MAVLink component id");
  app.add_option("--report", a.report, "write a self-contained HTML report (several inputs: one page each plus this summary)");
  app.add_flag("--combine", a.combine,
               "join several logs of one vehicle into one magnetometer flight fit: one result per compass (matched by device id), "
               "written once as <first-stem>-combined (--sensors mag; the flight method)");
  app.add_flag("--list", a.list, "print what each file holds (streams, rates, raw or calibrated) without calibrating");
  app.add_option("--export-samples", a.export_samples,
                 "write the raw samples as imucal CSV and exit (single input): the firmware's calibration undone, instance n "
                 "of each sensor in FILE.n.csv (0 in FILE)");
  app.add_option("--export-samples-as", a.export_as, "raw (default: decalibrated) or logged (the values as the log holds them)")
      ->check(CLI::IsMember({"raw", "logged"}));
  app.add_option("--thermal", a.thermal,
                 "thermal compensation (TC_A/TC_G/TC_B, INS_TCALn): auto (default: when the input is a still warm-up), on, off")
      ->check(CLI::IsMember({"auto", "on", "off"}));
  app.add_option("--method", a.method,
                 "magnetometer method: sphere (magnitude, needs a tumble), flight (WMM vector and the log's attitude), auto "
                 "(default: flight when the samples cover only part of the sphere and the log holds attitude)")
      ->check(CLI::IsMember({"auto", "sphere", "flight"}));
  app.add_option("--thermal-block", a.thermal_block_s, "thermal fit: still data averaged in blocks of this many s (default 2)");
  app.add_flag("--project", a.project, "let --export drop what the firmware cannot store (reports the error)");
  app.add_option("--out", a.out_dir, "write <input-stem>.json for each input into this folder");
  app.add_option("--json", a.json_file, "write the JSON result of a single input to this file");
  app.add_option("-j,--jobs", a.jobs, "files processed in parallel (default 1)");
  app.add_flag("-q,--quiet", a.quiet, "print only failures");
  app.add_flag("-v,--verbose", a.verbose, "print solver details, every feature point, every hold found or refused and every warning");
  app.add_flag("--version", a.show_version, "print the version and exit");
}

Expected<JobOptions> job_options(const CliArgs& a, const CLI::App& app, const Registry& registry) {
  if (auto r = check_ranges(a, app); !r) return r.error();
  JobOptions jo;
  jo.verbose = a.verbose;
  if (auto r = names_and_position(a, registry, jo); !r) return r.error();
  jo.gravity_given = app.count("--gravity") > 0;
  jo.field_given = app.count("--field-gauss") > 0;
  for (const auto& e : a.exports)
    if (auto r = registry.exporter(e); !r || e == "json") return bad("--export takes px4 or ardupilot, not '" + e + "'");
  jo.exports = a.exports;
  jo.list_only = a.list;
  jo.reader.mavlink_sysid = a.sysid;
  jo.reader.mavlink_compid = a.compid;
  jo.plots = !a.report.empty();
  jo.export_samples = a.export_samples;
  jo.export_logged = a.export_as == "logged";
  if (app.count("--export-samples-as") > 0 && a.export_samples.empty()) return bad("--export-samples-as goes with --export-samples");
  // --list and --export-samples do not calibrate: what needs a calibration would do nothing.
  if ((a.list || !a.export_samples.empty()) && (!a.exports.empty() || !a.report.empty()))
    return bad(std::string(a.list ? "--list" : "--export-samples") + " does not calibrate: --export and --report need a calibration");
  if (!a.export_samples.empty() && a.inputs.size() != 1) return bad("--export-samples takes a single input");
  jo.export_options.allow_projection = a.project;
  jo.export_dir = !a.out_dir.empty() ? a.out_dir : !a.json_file.empty() ? fs::path(a.json_file).parent_path().string() : ".";
  jo.reader.mat_variable = a.var;
  jo.reader.assumed_period_s = a.period_s;
  // Each job's own threads (reader, solver): the cores shared out among the jobs.
  const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
  const unsigned per_job = std::max(1u, cores / static_cast<unsigned>(a.jobs));
  jo.reader.threads = a.jobs > 1 ? per_job : 0;
  jo.format = a.format;
  jo.gyro_file = a.gyro_file;
  SolverOptions so;
  so.robust = jo.accel.solver_options.robust;
  so.robust_scale = a.robust_scale;
  so.max_iterations = a.max_iter;
  so.threads = per_job;
  jo.accel.model = a.accel_model;
  jo.accel.solver = a.solver;
  jo.accel.gravity_mps2 = a.gravity;
  jo.accel.solver_options = so;
  jo.accel.static_options.min_hold_s = a.min_hold_s;
  jo.accel.static_options.window_s = a.window_s;
  jo.mag.model = a.mag_model;
  jo.mag.solver = a.solver;
  jo.mag.solver_options = so;
  if (app.count("--field-gauss") > 0) jo.mag.field_gauss = a.field_gauss;
  jo.thermal.mode = a.thermal == "on" ? ThermalTaskOptions::Mode::kOn
                  : a.thermal == "off" ? ThermalTaskOptions::Mode::kOff : ThermalTaskOptions::Mode::kAuto;
  jo.thermal.block_s = a.thermal_block_s;
  jo.mag_method = a.method;
  std::string why;
  if (!jo.accel.is_valid(&why) || !jo.mag.is_valid(&why) || !jo.reader.is_valid(&why)) return bad(why);
  if (!jo.thermal.is_valid(&why)) return bad("--thermal-block: " + why);
  return jo;
}

int print_field(const CliArgs& a) {

    // imucal-batch --field LAT,LON[,ALT_M[,DATE]]
    std::vector<std::string> f;
    std::stringstream ss(a.field_query);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (f.size() < 2 || f.size() > 4) return usage_error("--field takes LAT,LON[,ALT_M[,DATE]]");
    GeoPosition p;
    try {
      p.lat_deg = std::stod(f[0]);
      p.lon_deg = std::stod(f[1]);
      if (f.size() > 2) p.alt_m = std::stod(f[2]);
    } catch (const std::exception&) {
      return usage_error("--field " + a.field_query + ": LAT, LON and ALT_M must be numbers");
    }
    if (f.size() > 3) {
      auto y = parse_year(f[3]);
      if (!y) return usage_error(y.error().message);
      p.year = *y;
    }
    p.source = "user";
    auto fm = field_model_from_string(a.field_model);
    if (!fm) return usage_error("--field-model: " + fm.error().message);
    auto ef = expected_field(p, *fm);
    if (!ef) return usage_error(ef.error().message);
    for (const auto& w : ef->warnings) std::cerr << "imucal-batch: warning: " << w << "\n";
    if (!a.json_file.empty()) {
      if (auto c = check_writable(a.json_file); !c) return usage_error("--json: " + c.error().message);
      if (auto w = write_file_atomic(a.json_file, field_to_json(*ef, p)); !w) {
        std::cerr << "imucal-batch: " << w.error().message << "\n";
        return 1;
      }
    }
    (a.json_file == "-" ? std::cerr : std::cout) << fmt::format("{} at {:.6f}, {:.6f}, {:.1f} m on {}:\n  F {:.1f} nT  H {:.1f} nT  X {:.1f} nT  Y {:.1f} nT  Z {:.1f} nT\n"
                             "  I {:.3f} deg  D {:.3f} deg\n  normal gravity {:.6f} m/s^2\n",
                             ef->model, p.lat_deg, p.lon_deg, p.alt_m, ef->date, ef->F_nT, ef->H_nT, ef->X_nT, ef->Y_nT,
                             ef->Z_nT, ef->I_deg, ef->D_deg, ef->g_mps2);
    return 0;
}

Expected<std::vector<std::string>> json_paths(const CliArgs& a) {
  // Output names must not collide.
  if (a.out_dir == "-") return bad("--out takes a folder; --json - writes the JSON of one input to standard output");
  std::vector<std::string> out_paths(a.inputs.size());
  if (!a.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(a.out_dir, ec);
    if (ec) return bad("--out " + a.out_dir + ": " + ec.message());
    std::set<std::string> seen;
    for (std::size_t i = 0; i < a.inputs.size(); ++i) {
      out_paths[i] = (fs::path(a.out_dir) / (fs::path(a.inputs[i]).stem().string() + ".json")).string();
      if (!seen.insert(out_paths[i]).second)
        return bad("two inputs would both write " + out_paths[i] + "; rename one or run them separately");
    }
  } else if (!a.json_file.empty()) {
    out_paths[0] = a.json_file;
  }
  if (a.report == "-" && a.inputs.size() != 1) return bad("--report - takes a single input (several write one page each)");
  return out_paths;
}

}  // namespace imucal::batch

// imucal-tui: live calibration from a Pixhawk over MAVLink (or a replayed log), on an ncurses
// screen or, with --auto, without keys for scripts and tests.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fmt/format.h>
#include <iostream>

#include "../common/option_range.hpp"
#include "imucal/usb_boards.hpp"
#include "outputs.hpp"
#include "progress_text.hpp"
#include "screen.hpp"
#include "sources.hpp"
#include "vehicle_write.hpp"

using namespace imucal;
using namespace imucal::tui;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

constexpr const char* kExamples = R"(
Examples:
  imucal-tui                        the only Pixhawk on USB (asks when there are several)
  imucal-tui /dev/ttyACM0           that port; follow the screen
  imucal-tui --list                 Pixhawk-family boards on USB, with their ports
  imucal-tui udp:14550              SITL or a radio bridged to UDP (listen)
  imucal-tui flight.tlog --speed 4  replay any log imucal-batch reads through the same screen
  imucal-tui /dev/ttyACM0 --auto --out result.json --timeout 600
                                    no keys: collect until coverage is met, write result.json,
                                    result.params/.param and result.tlog; exit 0, or 1 with the reason

Exit status: 0 calibrated (and written, with --write), 1 failed (reason on stderr), 2 usage error.
)";

int list_boards() {
  std::string note;
  const auto boards = find_boards("/sys", "/dev", &note);
  if (!note.empty()) std::cout << "(" << note << ")\n";
  if (boards.empty()) {
    std::cout << "no Pixhawk-family board found on USB (plugged in? a charge-only cable?)\n";
    return 1;
  }
  for (const UsbBoard& b : boards) {
    std::cout << fmt::format("{}  {:04x}:{:04x}  {}  serial {}{}\n    port {}{}\n", b.tty.empty() ? "(no tty)" : b.tty, b.vid, b.pid, b.board,
                             b.serial.empty() ? "?" : b.serial, b.bootloader ? "  (bootloader: wait for the firmware)" : "",
                             b.tty.empty() ? "none (cdc_acm not bound?)" : b.tty, b.by_id.empty() ? "" : "  " + b.by_id);
  }
  return 0;
}

// No port given: the only board, or ask.
Expected<std::pair<std::string, std::string>> pick_board(bool can_ask) {
  std::vector<UsbBoard> usable;
  for (const UsbBoard& b : find_boards())
    if (!b.bootloader && !b.tty.empty()) usable.push_back(b);
  if (usable.empty())
    return make_error(ErrorCode::kNotFound, "no Pixhawk-family board found on USB; give a port (/dev/ttyACM0, udp:14550) or a log file");
  if (usable.size() == 1) return std::make_pair(usable[0].tty, usable[0].serial);
  if (!can_ask) {
    std::string l;
    for (const auto& b : usable) l += "\n  " + b.tty + "  " + b.board + "  serial " + b.serial;
    return make_error(ErrorCode::kInvalidArgument, "several boards found; name one:" + l);
  }
  for (std::size_t i = 0; i < usable.size(); ++i)
    std::cout << fmt::format("  {}) {}  {}  serial {}\n", i + 1, usable[i].tty, usable[i].board, usable[i].serial);
  std::cout << "which board? " << std::flush;
  std::size_t k = 0;
  if (!(std::cin >> k) || k < 1 || k > usable.size()) return make_error(ErrorCode::kInvalidArgument, "no board chosen");
  return std::make_pair(usable[k - 1].tty, usable[k - 1].serial);
}

std::string serial_of(const std::string& port) {
  std::error_code ec;
  const auto real = std::filesystem::canonical(port, ec);
  if (ec) return {};
  for (const UsbBoard& b : find_boards())
    if (!b.tty.empty() && std::filesystem::canonical(b.tty, ec) == real) return b.serial;
  return {};
}

struct RunOptions {
  bool automatic = false, write = false, quiet = false;
  double timeout_s = 600;
  std::string out = "imucal-result.json";
  std::string restore;
  std::string restore_backup;  // the vehicle's values before a --restore
  bool all_parameters = false;  // --restore: not only calibration parameters
};

// Waits until the vehicle's parameter list is read (restore needs the types).
// What to do while nothing is heard, for this kind of link.
std::string connect_hint(const LinkSpec& spec) {
  switch (spec.kind) {
    case LinkSpec::Kind::kUdpListen:
      return fmt::format("listening on UDP port {}: nothing heard yet; start SITL or point the radio bridge (mavproxy --out) at this port",
                         spec.port);
    case LinkSpec::Kind::kUdpSend:
      return fmt::format("sending to {}:{}: no heartbeat back yet; is the vehicle (or SITL) there and answering?", spec.path, spec.port);
    case LinkSpec::Kind::kSerial: break;
  }
  return "connect the board to " + spec.path + " (USB or radio); waiting for its heartbeat";
}

bool wait_params(Session& session, Source& src, double timeout_s) {
  const std::int64_t t0 = wall_us();
  while (!g_stop && static_cast<double>(wall_us() - t0) * 1e-6 < timeout_s) {
    src.step(session, 20);
    const auto s = session.snapshot();
    if (s.phase != SessionPhase::kConnecting && s.phase != SessionPhase::kParameters) {
      // What a vehicle sends right after its list (PX4's _HASH_CHECK, a value that changed
      // meanwhile) belongs in the view a backup is taken from: half a second more of the link.
      const std::int64_t t1 = wall_us();
      while (!g_stop && wall_us() - t1 < 500000) src.step(session, 20);
      return true;
    }
  }
  return false;
}

// How collection ended: finished (or the log ended), or the reason it stopped short.
struct Collected {
  bool ended = false;          // the replayed log ran out
  std::string partial_reason;  // timeout or interrupt: the result is partial
};

Collected collect(Session& session, Source& src, const RunOptions& ro) {
  const std::int64_t t0 = wall_us();
  std::uint64_t seen = 0;
  while (!g_stop) {
    const bool more = src.step(session, 20);
    const SessionSnapshot s = session.snapshot();
    // Every new event once (the snapshot keeps the last few).
    const std::uint64_t fresh = std::min<std::uint64_t>(s.events_total - seen, s.events.size());
    for (std::size_t i = s.events.size() - fresh; i < s.events.size() && !ro.quiet; ++i)
      std::cerr << fmt::format("[{:6.1f} s] {}\n", static_cast<double>(wall_us() - t0) * 1e-6, s.events[i]);
    seen = s.events_total;
    if (s.phase == SessionPhase::kFinished) return {};
    if (!more) return {true, ""};
    if (static_cast<double>(wall_us() - t0) * 1e-6 > ro.timeout_s)
      return {false, fmt::format("timed out after {:.0f} s: {}", ro.timeout_s, missing_reason(s, !src.live()))};
  }
  return {false, "interrupted: " + missing_reason(session.snapshot(), !src.live())};
}

// A session cut short: the recording and the partial result (marked so) are kept; exit 1.
int save_partial(Session& session, const Registry& registry, const RunOptions& ro, const std::string& reason) {
  std::cerr << "imucal-tui: " << reason << "\n";
  const SessionSnapshot s = session.snapshot();
  if (s.frames == 0 && !s.have_accel && !s.have_mag) {
    std::cerr << "imucal-tui: nothing was received from a vehicle: no files written\n";
    return 1;
  }
  const Saved saved = save_session(session, registry, OutputPaths::from_out(ro.out, s.firmware), reason);
  std::cout << saved.summary;
  for (const auto& w : saved.written) std::cout << "  wrote " << w << "\n";
  for (const auto& e : saved.errors) std::cerr << "imucal-tui: " << e << "\n";
  std::cerr << "imucal-tui: the result is PARTIAL (\"partial\": true in " << ro.out
            << "): no parameter file, nothing written to the vehicle; the recording replays with imucal-tui FILE.tlog\n";
  return 1;
}

int run_auto(Session& session, Source& src, const Registry& registry, const RunOptions& ro) {
  const Collected c = collect(session, src, ro);
  if (!c.partial_reason.empty()) return save_partial(session, registry, ro, c.partial_reason);
  const SessionSnapshot before = session.snapshot();
  if (c.ended && before.phase != SessionPhase::kFinished && !ro.quiet)
    std::cerr << "imucal-tui: " << log_end_note(before) << "\n";
  const OutputPaths paths = OutputPaths::from_out(ro.out, before.firmware);
  Saved saved = save_session(session, registry, paths);
  std::cout << saved.summary;
  for (const auto& w : saved.written) std::cout << "  wrote " << w << "\n";
  for (const auto& e : saved.errors) std::cerr << "imucal-tui: " << e << "\n";
  if (!saved.errors.empty() || !saved.result.failures.empty() || saved.result.calibrations.empty()) return 1;
  if (ro.write) {
    auto params = session.parameters_for(saved.result);
    if (!params) {
      std::cerr << "imucal-tui: cannot write: " << params.error().message << "\n";
      return 1;
    }
    return write_with_rollback(session, src, *params, paths.backup, 60, g_stop);
  }
  return 0;
}

int run_screen(Session& session, Source& src, const Registry& registry, const RunOptions& ro) {
  Screen screen;
  std::string prompt, pending;  // pending: the action a y/n prompt confirms
  Rollback rollback;            // a write that fails part-way is undone
  bool saved_once = false;
  std::optional<InputResult> result;
  OutputPaths paths;
  std::int64_t last_draw = 0;
  bool ended = false;
  while (!g_stop) {
    if (!ended && !src.step(session, 20)) {
      ended = true;
      prompt = "the log has ended: s saves, q quits";
    }
    if (ended) ::usleep(20000);
    if (auto m = rollback.poll(session); !m.empty()) prompt = m;
    const int k = screen.key();
    const SessionSnapshot s = session.snapshot();
    if (k != -1) {
      if (!pending.empty()) {
        if (k == 'y' || k == 'Y') {
          if (pending == "quit") return 0;
          if (pending == "write" || pending == "restore") {
            Expected<ParamSet> params = pending == "write" ? session.parameters_for(*result) : load_param_file(paths.backup);
            if (!params) prompt = "cannot: " + params.error().message;
            else {
              std::vector<std::string> names;
              for (const auto& [n, v] : *params) names.push_back(n);
              auto backup = pending == "write" ? session.backup_text(names) : Expected<std::string>(std::string());
              if (!backup) prompt = "not writing: " + backup.error().message;
              else if (pending == "write" && !write_file_atomic(paths.backup, *backup)) prompt = "not writing: backup failed";
              else if (auto w = session.write_parameters(*params); !w) prompt = w.error().message;
              else {
                prompt = pending == "write" ? "writing; backup in " + paths.backup : "restoring " + paths.backup;
                if (pending == "write") rollback.arm(*backup, paths.backup);
              }
            }
          }
        } else {
          prompt.clear();
        }
        pending.clear();
      } else if (k == 'q') {
        if (!saved_once && (s.accel_points > 0 || s.mag_samples > 0)) pending = "quit", prompt = "quit without saving? [y/N]";
        else return 0;
      } else if (k == '\t') {
        session.set_phase(s.phase == SessionPhase::kAccel ? SessionPhase::kMag : SessionPhase::kAccel);
      } else if (k == 'a') {
        session.accept_phase();
      } else if (k == 'd') {
        session.discard_last_point();
      } else if (k == 's') {
        paths = OutputPaths::from_out(ro.out, s.firmware);
        Saved sv = save_session(session, registry, paths);
        result = sv.result;
        saved_once = sv.errors.empty();
        prompt = sv.errors.empty() ? fmt::format("saved {} files ({}); {} calibrated, {} failed", sv.written.size(), paths.json,
                                                 sv.result.calibrations.size(), sv.result.failures.size())
                                   : "save failed: " + sv.errors.front();
      } else if (k == 'w') {
        if (!result || result->calibrations.empty()) prompt = "nothing to write yet: s saves a result first";
        else if (!src.live()) prompt = "replaying a log: there is no vehicle to write to";
        else pending = "write", prompt = fmt::format("write the calibration to the vehicle? the current values go to {} first [y/N]", paths.backup);
      } else if (k == 'r') {
        if (paths.backup.empty() || !std::filesystem::exists(paths.backup)) prompt = "no backup file yet (it is made by the first write)";
        else pending = "restore", prompt = "restore the values in " + paths.backup + "? [y/N]";
      }
    }
    const std::int64_t now = wall_us();
    if (now - last_draw > 100000 || k != -1) {
      screen.draw(session.snapshot(), src.describe(), prompt);
      last_draw = now;
    }
  }
  return 0;
}

// Every option in range and in a combination that does something (NaN is out of every range).
struct Goals {
  double tilt_deg, heading_deg;
};

std::string check_options(const CLI::App& app, const RunOptions& ro, double speed, double hold_s, double rate_hz,
                          double gaps_goal, Goals goals, int baud, int target) {
  const std::string r = cli::first_out_of_range({
      {"--tilt-goal", goals.tilt_deg, 0, 90, true},
      {"--heading-goal", goals.heading_deg, 0, 180, true},
      {"--speed", speed, 0, 1e6, false, true, " (0 = as fast as possible)"},
      {"--timeout", ro.timeout_s, 0, 1e7, true},
      // As imucal-batch's --window: a hold of 1e-9 s or a rate of 1e-9 Hz is accepted and fails later.
      {"--hold-s", hold_s, 0.5, 3600, false, true, " s (a shorter hold averages too few samples)"},
      {"--imu-rate", rate_hz, 1, 10000, false, true, " Hz"},
      {"--gaps-goal", gaps_goal, 0, 100, true},
      {"--baud", static_cast<double>(baud), 0, 2e7, true},
  });
  if (!r.empty()) return r;
  if (target != -1 && (target < 1 || target > 255)) return fmt::format("--target-sysid {} is out of range: a MAVLink system id is 1..255", target);
  if (ro.all_parameters && ro.restore.empty()) return "--all-parameters goes with --restore";
  if (ro.write && !ro.restore.empty()) return "--write and --restore do not go together (--restore writes the file)";
  if (ro.write && !ro.automatic) return "--write goes with --auto (on the screen, w writes)";
  if (app.count("--out") > 0 && !ro.restore.empty()) return "--out does nothing with --restore (its backup goes beside the file)";
  return {};
}

// Before the session: outputs that are inputs or each other, or cannot be written, are refused.
int check_files(const RunOptions& ro, const std::string& log_file) {
  if (ro.out == "-") {
    std::cerr << "imucal-tui: --out names the result JSON and the files beside it (.tlog, .params): it cannot be standard output\n";
    return 2;
  }
  std::vector<NamedPath> inputs, outputs;
  if (!log_file.empty()) inputs.push_back({"the replayed log", log_file});
  if (!ro.restore.empty()) {
    inputs.push_back({"--restore", ro.restore});
    outputs.push_back({"the backup before the restore", ro.restore_backup});
  } else {
    outputs = planned_outputs(ro.out);
  }
  if (auto c = check_outputs(inputs, outputs); !c) {
    std::cerr << "imucal-tui: " << c.error().message << "\n";
    return 2;
  }
  return 0;
}



// Every option as given.
struct TuiArgs {
  std::string source, accel_model = "diag_k", mag_model = "ellipsoid";
  RunOptions ro;
  bool list = false;
  int baud = 115200, target = -1;
  double speed = 1, hold_s = 1.5, rate_hz = 100, gaps_goal = 15, tilt_goal = 0.05, heading_goal = 0.5;
  std::string poses = "guide", field_model = "wmm";
  std::optional<double> lat, lon;
  double alt_m = 0;
};

void declare_options(CLI::App& app, TuiArgs& t) {
  RunOptions& ro = t.ro;
  app.add_option("SOURCE", t.source, "serial port, udp:PORT, udpout:HOST:PORT, or a log file to replay (default: the only board on USB)");
  app.add_flag("--list", t.list, "list Pixhawk-family boards on USB and exit");
  app.add_option("--baud", t.baud, "serial baud rate (USB ignores it; radios: 57600)")->capture_default_str();
  app.add_flag("--auto", ro.automatic, "no screen or keys: run the phases, save, exit 0 or 1");
  app.add_option("--out", ro.out, "result JSON; the .params/.param, .tlog and backup files go next to it")->capture_default_str();
  app.add_option("--timeout", ro.timeout_s, "--auto: give up after this many seconds")->capture_default_str();
  app.add_option("--speed", t.speed, "replay speed factor (0 = as fast as possible)")->capture_default_str();
  app.add_flag("--write", ro.write, "--auto: write the result to the vehicle (backup first, then read back)");
  app.add_option("--restore", ro.restore, "write this backup file's calibration values to its vehicle (backup first), read them back, exit");
  app.add_flag("--all-parameters", ro.all_parameters, "--restore: every parameter in the file, not only calibration ones");
  app.add_option("--lat", t.lat, "latitude, degrees (WMM field and local gravity; else the vehicle's GPS)");
  app.add_option("--lon", t.lon, "longitude, degrees");
  app.add_option("--alt-m", t.alt_m, "height above the ellipsoid, m");
  app.add_option("--field-model", t.field_model, "wmm (the WMM epoch of today) or wmmhr (with the crustal field)")
      ->check(CLI::IsMember({"wmm", "wmmhr"}))->capture_default_str();
  app.add_option("--accel-model", t.accel_model, "diag_k (default) or misalign");
  app.add_option("--mag-model", t.mag_model, "ellipsoid (default), diag_k, misalign");
  app.add_option("--hold-s", t.hold_s, "seconds of stillness (from when it began) that make a feature point")
      ->capture_default_str();
  app.add_option("--imu-rate", t.rate_hz, "IMU message rate to request, Hz")->capture_default_str();
  app.add_option("--tilt-goal", t.tilt_goal, "the accelerometer phase ends at this worst-case 1-sigma tilt error, deg")
      ->capture_default_str();
  app.add_option("--heading-goal", t.heading_goal, "the magnetometer phase also needs this worst-case 1-sigma heading error, deg")
      ->capture_default_str();
  app.add_option("--poses", t.poses, "guide: the course's poses are shown as guidance; course: all ten are required")
      ->check(CLI::IsMember({"guide", "course"}))->capture_default_str();
  app.add_option("--gaps-goal", t.gaps_goal, "magnetometer coverage goal: MotionCal gaps at most this, %")->capture_default_str();
  app.add_option("--target-sysid", t.target, "talk to this MAVLink system id (default: the first autopilot heard)");
  app.add_flag("-q,--quiet", ro.quiet, "--auto: no progress lines");
}

Error usage(const std::string& why) { return Error{ErrorCode::kInvalidArgument, why}; }

// The session's options from checked arguments (a bad position or model is a usage error).
Expected<SessionOptions> session_options(const CLI::App& app, const TuiArgs& t, const Registry& registry) {
  SessionOptions so;
  so.accel.model = t.accel_model;
  so.mag.model = t.mag_model;
  so.hold_s = t.hold_s;
  so.tilt_goal_deg = t.tilt_goal;
  so.heading_goal_deg = t.heading_goal;
  so.require_course_poses = t.poses == "course";
  so.imu_rate_hz = t.rate_hz;
  so.mag_gaps_goal_pct = t.gaps_goal;
  so.target_sysid = t.target;
  auto fm = field_model_from_string(t.field_model);
  if (!fm) return usage("--field-model: " + fm.error().message);
  so.field_model = *fm;
  if (t.lat) {
    GeoPosition p;
    p.lat_deg = *t.lat, p.lon_deg = *t.lon, p.alt_m = t.alt_m, p.source = "user";
    if (auto ef = expected_field(p, so.field_model); !ef) return usage("--lat/--lon/--alt-m: " + ef.error().message);  // --lat 95 was ignored silently
    so.position = p;
  } else if (app.count("--alt-m") > 0) {
    return usage("--alt-m goes with --lat and --lon (else the vehicle's GPS gives the height)");
  }
  std::string why;
  if (!so.accel.is_valid(&why) || !so.mag.is_valid(&why)) return usage(why);
  for (const std::string& m : {t.accel_model, t.mag_model})
    if (auto x = registry.model(m); !x) return usage(x.error().message);
  return so;
}

// The vehicle's link: the port or address given, else the only board on USB. Errors are
// runtime failures (exit 1) unless the code says a usage error.
Expected<std::unique_ptr<Source>> open_link(std::string source, int baud, bool automatic, SessionOptions* so) {
  std::string usb_serial;
  if (source.empty()) {
    auto b = pick_board(!automatic && ::isatty(0));
    if (!b) return Error{ErrorCode::kIo, b.error().message};
    source = b->first, usb_serial = b->second;
  }
  if (source.rfind("/dev/", 0) != 0 && source.rfind("udp", 0) != 0 && !std::filesystem::exists(source))
    return make_error(ErrorCode::kIo, source + ": no such log file or serial port (ports are /dev/ttyACM0, udp:14550, ...)");
  auto spec = parse_link_spec(source, baud);
  if (!spec) return usage(spec.error().message);
  if (usb_serial.empty() && spec->kind == LinkSpec::Kind::kSerial) usb_serial = serial_of(spec->path);
  so->connect_hint = connect_hint(*spec);
  std::vector<std::string> warnings;
  auto l = open_live(*spec, usb_serial, &warnings);
  if (!l) return Error{ErrorCode::kIo, l.error().message};
  for (const auto& w : warnings) std::cerr << "imucal-tui: warning: " << w << "\n";
  return std::unique_ptr<Source>(std::move(*l));
}

int fail(const Error& e) {
  std::cerr << "imucal-tui: " << e.message << "\n";
  return e.code == ErrorCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"imucal-tui: calibrate a Pixhawk's accelerometer and magnetometer live over MAVLink\n"
               "(USB serial or UDP), or replay a recorded log through the same session"};
  app.footer(kExamples);
  TuiArgs t;
  declare_options(app, t);
  RunOptions& ro = t.ro;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    // CLI11's own words, with the tool's name as every other message has it.
    std::cerr << "imucal-tui: " << e.what() << "\n(see imucal-tui --help)\n";
    return 2;
  }
  if (t.list) return list_boards();
  if (!ro.restore.empty()) ro.restore_backup = restore_backup_path(ro.restore);
  if (t.lat.has_value() != t.lon.has_value()) {
    std::cerr << "imucal-tui: --lat and --lon go together\n";
    return 2;
  }
  if (std::string why = check_options(app, ro, t.speed, t.hold_s, t.rate_hz, t.gaps_goal, Goals{t.tilt_goal, t.heading_goal}, t.baud, t.target);
      !why.empty()) {
    std::cerr << "imucal-tui: " << why << "\n(see imucal-tui --help)\n";
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  Registry registry = Registry::with_builtins();
  if (auto p = registry.load_plugins_from_env(); !p) return fail(usage(p.error().message));
  auto so = session_options(app, t, registry);
  if (!so) return fail(so.error());
  const std::string& source = t.source;
  const bool is_file = !source.empty() && std::filesystem::is_regular_file(source);
  if (!is_file && !source.empty() && std::filesystem::exists(source) && !std::filesystem::is_character_file(source))
    return fail(usage(source + ": not a log file or a serial port (a FIFO, directory or socket)"));
  if (int rc = check_files(ro, is_file ? source : ""); rc != 0) return rc;
  std::unique_ptr<Source> src;
  if (is_file) {
    auto r = open_replay(registry, source, t.speed);
    if (!r) return fail(Error{ErrorCode::kIo, r.error().message});
    src = std::move(*r);
    so->talk = false;
  } else {
    auto l = open_link(source, t.baud, ro.automatic, &*so);
    if (!l) return fail(l.error());
    src = std::move(*l);
  }
  Session session(registry, *so);
  if (!ro.restore.empty()) {
    if (!src->live()) return fail(usage("--restore needs a vehicle, not a log file"));
    if (!wait_params(session, *src, ro.timeout_s)) return fail(Error{ErrorCode::kIo, missing_reason(session.snapshot(), false)});
    return run_restore(session, *src, RestoreOptions{ro.restore, ro.restore_backup, ro.all_parameters, 60}, g_stop);
  }
  if (ro.automatic) return run_auto(session, *src, registry, ro);
  if (!::isatty(1)) return fail(usage("the screen needs a terminal; use --auto for scripts"));
  return run_screen(session, *src, registry, ro);
}

#include "screen.hpp"

#include <curses.h>

#include <algorithm>
#include <fmt/format.h>
#include <vector>

namespace imucal::tui {
namespace {

// MotionCal's bands: first cell and count, north to south (quality.hpp).
constexpr int kBandFirst[6] = {0, 1, 16, 50, 84, 99};
constexpr int kBandCount[6] = {1, 15, 34, 34, 15, 1};
constexpr const char* kBandName[6] = {"N cap ", "N 43-79", "N 0-43", "S 0-43", "S 43-79", "S cap "};

std::string vec(const Vec3& v, int prec) { return fmt::format("({:+8.{}f} {:+8.{}f} {:+8.{}f})", v.x(), prec, v.y(), prec, v.z(), prec); }

std::string bar(double frac, int width) {
  const int n = static_cast<int>(std::clamp(frac, 0.0, 1.0) * width + 0.5);
  return "[" + std::string(static_cast<std::size_t>(n), '#') + std::string(static_cast<std::size_t>(width - n), '.') + "]";
}

void line(int y, const std::string& text, attr_t attr = A_NORMAL) {
  if (y >= LINES) return;
  move(y, 0);
  clrtoeol();
  attron(attr);
  addnstr(text.c_str(), std::max(0, COLS - 1));
  attroff(attr);
}

std::string rates(const SessionSnapshot& s) {
  std::string r;
  for (const auto& [name, hz] : s.rates_hz)
    if (name == "SCALED_IMU" || name == "RAW_IMU" || name == "GPS_RAW_INT")
      r += fmt::format(" {} {:.0f}Hz", name == "GPS_RAW_INT" ? "GPS" : name, hz);
  return r;
}

// Units as the screen writes them (short).
std::string short_unit(const std::string& u) {
  if (u == "gauss") return "G";
  if (u == "m/s^2") return "m/s2";
  if (u == "normalized") return "(norm.)";
  return u;
}

std::string fit_row(const char* name, const LiveFit& f, bool accel) {
  if (!f.valid) return fmt::format(" {:<5} {}", name, f.error.empty() ? "no fit yet" : f.error);
  const std::string u = short_unit(f.unit);
  return fmt::format(" {:<5} rms {:.4g} -> {:.4g} {}  max {:.3g} {}  {} {:.3g} deg  target {}", name, f.before.rms, f.after.rms, u,
                     f.after.max, u, accel ? "tilt" : "heading", accel ? f.tilt_error_deg : f.heading_error_deg, f.target);
}

// Every parameter with its unit, wrapped to `width` columns.
std::vector<std::string> params_rows(const LiveFit& f, int width) {
  std::vector<std::string> rows{"     "};
  for (std::size_t i = 0; i < f.names.size(); ++i) {
    const std::string u = i < f.units.size() ? short_unit(f.units[i]) : "";
    const std::string item = fmt::format(" {}={:.4g}+-{:.2g}{}{}", f.names[i], f.values[i], i < f.sigma.size() ? f.sigma[i] : 0.0,
                                         u.empty() ? "" : " ", u);
    if (static_cast<int>(rows.back().size() + item.size()) > width) rows.push_back("     ");
    rows.back() += item;
  }
  return rows;
}

}  // namespace

std::string coverage_rows(const SessionSnapshot& s, int width) {
  std::string out;
  for (int b = 0; b < 6; ++b) {
    std::string row = std::string(kBandName[b]) + " ";
    const int n = kBandCount[b];
    for (int k = 0; k < n && static_cast<int>(row.size()) < width; ++k) {
      const int c = s.mag_cells[static_cast<std::size_t>(kBandFirst[b] + k)];
      row += c >= 3 ? '#' : c > 0 ? '+' : '.';
    }
    out += row + "\n";
  }
  return out;
}

Screen::Screen() {
  initscr();
  cbreak();
  noecho();
  keypad(stdscr, TRUE);
  nodelay(stdscr, TRUE);
  curs_set(0);
  if (has_colors()) {
    start_color();
    use_default_colors();
    init_pair(1, COLOR_GREEN, -1);
    init_pair(2, COLOR_RED, -1);
    init_pair(3, COLOR_YELLOW, -1);
    colour_ = true;
  }
}

Screen::~Screen() { endwin(); }

int Screen::key() {
  const int k = getch();
  return k == ERR ? -1 : k;
}

void Screen::draw(const SessionSnapshot& s, const std::string& where, const std::string& prompt) {
  const attr_t good = colour_ ? COLOR_PAIR(1) : A_NORMAL, bad = colour_ ? COLOR_PAIR(2) | A_BOLD : A_BOLD;
  erase();
  int y = 0;
  std::string fw = s.firmware.empty() ? "firmware ?" : s.firmware + (s.firmware_version.empty() ? "" : " " + s.firmware_version);
  std::string gps = s.gps ? fmt::format("GPS fix {}", s.gps->fix_type) : "no GPS";
  std::string wmm = s.field ? fmt::format("WMM F {:.0f} nT I {:.1f} deg", s.field->F_nT, s.field->I_deg) : "no WMM";
  // What matters most comes first, so that 80 columns show it.
  line(y++, fmt::format("{} | {} MAVLink{} |{} | {} | {}", s.link_up ? "LINK UP" : "LINK DOWN", fw, s.mavlink_version, rates(s), gps, wmm),
       A_REVERSE);
  line(y++, fmt::format("port {} | frames {} bad CRC {} lost {}", where, s.frames, s.bad_crc, s.lost_frames));
  line(y++, "status: " + s.status, s.link_up ? A_NORMAL : bad);
  const auto tab = [&](SessionPhase p, const char* n) { return s.phase == p ? fmt::format("[{}]", n) : fmt::format(" {} ", n); };
  line(y++, fmt::format("phase: {} {} {} {} {}   params {}/{}   elapsed {:.0f} s", tab(SessionPhase::kConnecting, "connect"),
                        tab(SessionPhase::kParameters, "params"), tab(SessionPhase::kAccel, "ACCEL"), tab(SessionPhase::kMag, "MAG"),
                        tab(SessionPhase::kFinished, "done"), s.params_received, s.params_total, s.elapsed_s));
  line(y++, "> " + s.instruction, A_BOLD);
  line(y++, fmt::format(" accel raw {} cal {} m/s2  {}", vec(s.accel_raw, 3), vec(s.accel_cal, 3), s.accel_source));
  line(y++, fmt::format(" mag   raw {} G cal {} {} {}", vec(s.mag_raw, 3), vec(s.mag_cal, 3), short_unit(s.mag_cal_unit), s.mag_source));
  if (!s.accel_refusal.empty()) line(y++, " ACCEL REFUSED: " + s.accel_refusal, bad);
  if (!s.mag_refusal.empty()) line(y++, " MAG REFUSED: " + s.mag_refusal, bad);
  // Pose checklist (the course's LED): two rows of five.
  std::size_t done = 0;
  for (const PoseCheck& p : s.poses) done += p.done ? 1 : 0;
  line(y++, fmt::format(" course poses {}/10 (guide)  points {}  hold {} {}", done, s.accel_points, bar(s.hold_progress, 20),
                        s.still ? "still: " + s.current_pose : "moving"));
  if (s.phase == SessionPhase::kAccel || s.phase == SessionPhase::kMag) {
    const std::string& need = s.phase == SessionPhase::kAccel ? s.accel_progress : s.mag_progress;
    line(y++, need.empty() ? std::string(" goal met: press a to go on") : " still needed: " + need);
  }
  for (int row = 0; row < 2; ++row) {
    move(y, 0);
    clrtoeol();
    addstr("  ");
    for (std::size_t i = static_cast<std::size_t>(row) * 5; i < std::min<std::size_t>(s.poses.size(), static_cast<std::size_t>(row) * 5 + 5); ++i) {
      const PoseCheck& p = s.poses[i];
      if (p.done) attron(good | A_BOLD);
      addnstr(fmt::format("[{}] {:<10} ", p.done ? 'x' : ' ', p.name).c_str(), std::max(0, COLS - getcurx(stdscr) - 1));
      if (p.done) attroff(good | A_BOLD);
    }
    ++y;
  }
  // Coverage map and numbers.
  line(y++, fmt::format(" mag coverage: gaps {:.1f} %  sections {}/80  samples {}  {}", s.mag_gaps_pct, s.mag_sections, s.mag_samples,
                        bar(1 - s.mag_gaps_pct / 100, 20)));
  const std::string rows = coverage_rows(s, COLS - 2);
  std::size_t a = 0;
  while (a < rows.size() && y < LINES - 8) {
    const std::size_t b = rows.find('\n', a);
    line(y++, "  " + rows.substr(a, b - a));
    a = b + 1;
  }
  line(y++, " fit (|calibrated| - target, before -> after; worst-case 1 sigma angle)", A_UNDERLINE);
  line(y++, fit_row("accel", s.accel_fit, true));
  if (s.accel_fit.valid)
    for (const std::string& r : params_rows(s.accel_fit, COLS - 1))
      if (y < LINES - 5) line(y++, r);
  line(y++, fit_row("mag", s.mag_fit, false));
  if (s.mag_fit.valid)
    for (const std::string& r : params_rows(s.mag_fit, COLS - 1))
      if (y < LINES - 4) line(y++, r);
  if (!s.accel_fit.verdict.empty() && s.phase == SessionPhase::kAccel) line(y++, " verdict: " + s.accel_fit.verdict);
  if (!s.mag_fit.verdict.empty() && s.phase != SessionPhase::kAccel) line(y++, " verdict: " + s.mag_fit.verdict);
  if (!s.advice.empty()) line(y++, " next: " + s.advice, colour_ ? COLOR_PAIR(3) : A_NORMAL);
  if (s.write.state != WriteProgress::State::kIdle)
    line(y++, fmt::format(" write: {}/{} written, {}/{} read back  {}", s.write.written, s.write.total, s.write.verified, s.write.total,
                          s.write.message),
         s.write.state == WriteProgress::State::kFailed ? bad : A_NORMAL);
  for (std::size_t i = s.events.size() > 2 ? s.events.size() - 2 : 0; i < s.events.size() && y < LINES - 1; ++i)
    line(y++, " - " + s.events[i]);
  line(LINES - 1,
       prompt.empty() ? std::string(" Tab phase  a accept  d drop point  s save  w write vehicle  r restore  q quit") : " " + prompt,
       A_REVERSE);
  refresh();
}

}  // namespace imucal::tui

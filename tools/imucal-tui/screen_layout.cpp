#include "screen_layout.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace imucal::tui {

namespace {

// MotionCal's bands: first cell and count, north to south (quality.hpp).
constexpr int kBandFirst[6] = {0, 1, 16, 50, 84, 99};
constexpr int kBandCount[6] = {1, 15, 34, 34, 15, 1};
constexpr const char* kBandName[6] = {"N cap", "N 43-79", "N 0-43", "S 0-43", "S 43-79", "S cap"};

std::string vec(const Vec3& v, int prec) { return fmt::format("({:+.{}f} {:+.{}f} {:+.{}f})", v.x(), prec, v.y(), prec, v.z(), prec); }

std::string bar(double frac, int width) {
  const int n = static_cast<int>(std::clamp(frac, 0.0, 1.0) * width + 0.5);
  std::string b(static_cast<std::size_t>(width + 2), '.');
  b.front() = '[', b.back() = ']';
  std::fill_n(b.begin() + 1, n, '#');
  return b;
}

// Units as the screen writes them (short).
std::string short_unit(const std::string& u) {
  if (u == "gauss") return "G";
  if (u == "m/s^2") return "m/s2";
  if (u == "normalized") return "(norm.)";
  return u;
}

std::string rates(const SessionSnapshot& s) {
  std::string r;
  for (const auto& [name, hz] : s.rates_hz)
    if (name == "SCALED_IMU" || name == "RAW_IMU" || name == "GPS_RAW_INT")
      r += fmt::format(" {} {:.0f}Hz", name == "GPS_RAW_INT" ? "GPS" : name, hz);
  return r;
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

struct Builder {
  int width;
  std::vector<Row> rows;
  void add(const std::string& text, int priority, Style st = Style::kNormal) { rows.push_back({{{text, st}}, priority}); }
  void wrapped(const std::string& text, int priority, Style st, const std::string& indent, int max_lines) {
    for (const std::string& l : wrap(text, width - 1, indent, max_lines)) add(l, priority, st);
  }
};

void header_rows(const SessionSnapshot& s, const std::string& where, Builder& b) {
  // A log without MAVLink or firmware (CSV) shows "firmware none", not "?" and "MAVLink0".
  const std::string fw = !s.firmware.empty() ? s.firmware + (s.firmware_version.empty() ? "" : " " + s.firmware_version)
                         : s.frames == 0 && (s.have_accel || s.have_mag) ? "firmware none"
                                                                          : "firmware ?";
  const std::string link = s.mavlink_version > 0 ? fmt::format(" MAVLink{}", s.mavlink_version) : "";
  const std::string gps = s.gps ? fmt::format("GPS fix {}", s.gps->fix_type) : "no GPS";
  const std::string wmm = s.field ? fmt::format("WMM F {:.0f} nT I {:.1f} deg", s.field->F_nT, s.field->I_deg) : "no WMM";
  b.add(fmt::format("{} | {}{} |{} | {} | {}", s.link_up ? "LINK UP" : "LINK DOWN", fw, link, rates(s), gps, wmm),
        0, Style::kBar);
  b.add(fmt::format("port {} | frames {} bad CRC {} lost {}", where, s.frames, s.bad_crc, s.lost_frames), 4);
  b.wrapped("status: " + s.status, 1, s.link_up ? Style::kNormal : Style::kBad, "        ", 3);
  const auto tab = [&](SessionPhase p, const char* n) { return s.phase == p ? fmt::format("[{}]", n) : fmt::format(" {} ", n); };
  b.add(fmt::format("phase: {} {} {} {} {}   params {}/{}   elapsed {:.0f} s", tab(SessionPhase::kConnecting, "connect"),
                    tab(SessionPhase::kParameters, "params"), tab(SessionPhase::kAccel, "ACCEL"), tab(SessionPhase::kMag, "MAG"),
                    tab(SessionPhase::kFinished, "done"), s.params_received, s.params_total, s.elapsed_s),
        1);
  b.wrapped("> " + s.instruction, 0, Style::kBold, "  ", 3);
  // The readings, then where they come from if that fits too.
  auto reading = [&](std::string text, const std::string& source) {
    if (static_cast<int>(text.size() + 1 + source.size()) < b.width) text += " " + source;
    b.add(text, 2);
  };
  reading(fmt::format(" accel raw {} cal {} m/s2", vec(s.accel_raw, 3), vec(s.accel_cal, 3)), s.accel_source);
  reading(fmt::format(" mag   raw {} G cal {} {}", vec(s.mag_raw, 3), vec(s.mag_cal, 3), short_unit(s.mag_cal_unit)), s.mag_source);
  if (!s.accel_refusal.empty()) b.wrapped(" ACCEL REFUSED: " + s.accel_refusal, 0, Style::kBad, "   ", 2);
  if (!s.mag_refusal.empty()) b.wrapped(" MAG REFUSED: " + s.mag_refusal, 0, Style::kBad, "   ", 2);
}

void accel_rows(const SessionSnapshot& s, Builder& b, bool current) {
  std::size_t done = 0;
  for (const PoseCheck& p : s.poses) done += p.done ? 1 : 0;
  b.add(fmt::format(" course poses {}/10 (guide)  points {}  hold {} {}", done, s.accel_points, bar(s.hold_progress, 20),
                    s.still ? "still: " + s.current_pose : "moving"),
        current ? 1 : 5);
  if (current) b.wrapped(s.accel_progress.empty() ? " goal met: press a to go on" : " still needed: " + s.accel_progress, 1,
                         Style::kNormal, "   ", 2);
  for (std::size_t row = 0; row < 2; ++row) {
    Row r{{{"  ", Style::kNormal}}, current ? 3 : 6};
    for (std::size_t i = row * 5; i < std::min<std::size_t>(s.poses.size(), row * 5 + 5); ++i) {
      const PoseCheck& p = s.poses[i];
      r.parts.push_back({fmt::format("[{}] {:<10} ", p.done ? 'x' : ' ', p.name), p.done ? Style::kGood : Style::kNormal});
    }
    b.rows.push_back(r);
  }
}

void mag_rows(const SessionSnapshot& s, Builder& b, bool current) {
  b.add(fmt::format(" mag coverage: gaps {:.1f} %  sections {}/80  samples {}  {}", s.mag_gaps_pct, s.mag_sections, s.mag_samples,
                    bar(1 - s.mag_gaps_pct / 100, 20)),
        current ? 1 : 4);
  if (current) b.wrapped(s.mag_progress.empty() ? " goal met: press a to go on" : " still needed: " + s.mag_progress, 1,
                         Style::kNormal, "   ", 2);
  for (const std::string& m : coverage_map(s)) b.add("  " + m, current ? 2 : 6);
}

void fit_rows(const SessionSnapshot& s, Builder& b) {
  const bool in_accel = s.phase == SessionPhase::kAccel, in_mag = s.phase == SessionPhase::kMag;
  const bool done = s.phase == SessionPhase::kFinished;
  b.add(" fit (|calibrated| - target, before -> after; worst-case 1 sigma angle)", 5, Style::kUnder);
  b.wrapped(fit_row("accel", s.accel_fit, true), in_accel ? 1 : 3, Style::kNormal, "       ", in_accel ? 2 : 1);
  if (s.accel_fit.valid)
    for (const std::string& r : params_rows(s.accel_fit, b.width - 1)) b.add(r, in_accel ? 2 : done ? 3 : 5);
  b.wrapped(fit_row("mag", s.mag_fit, false), in_mag ? 1 : 3, Style::kNormal, "       ", in_mag ? 2 : 1);
  if (s.mag_fit.valid)
    for (const std::string& r : params_rows(s.mag_fit, b.width - 1)) b.add(r, in_mag || done ? 2 : 5);
  const std::string& verdict = in_accel ? s.accel_fit.verdict : s.mag_fit.verdict;
  if (!verdict.empty()) b.wrapped(" verdict: " + verdict, 3, Style::kNormal, "   ", 2);
  if (!s.advice.empty() && s.advice != s.accel_progress && s.advice != s.mag_progress)  // "next: next pose: ..." said it twice
    b.wrapped(s.advice.rfind("next ", 0) == 0 ? " " + s.advice : " next: " + s.advice, 1, Style::kWarn, "   ", 4);
  if (s.write.state != WriteProgress::State::kIdle)
    b.add(fmt::format(" write: {}/{} written, {}/{} read back  {}", s.write.written, s.write.total, s.write.verified, s.write.total,
                      s.write.message),
          0, s.write.state == WriteProgress::State::kFailed ? Style::kBad : Style::kNormal);
  for (std::size_t i = s.events.size() > 3 ? s.events.size() - 3 : 0; i < s.events.size(); ++i)
    b.wrapped(" - " + s.events[i], 7 + static_cast<int>(s.events.size() - i), Style::kNormal, "   ", 3);  // not cut at 80 columns
}

}  // namespace

std::string Row::text() const {
  std::string t;
  for (const Segment& p : parts) t += p.text;
  return t;
}

std::vector<std::string> wrap(const std::string& text, int width, const std::string& indent, int max_lines) {
  std::vector<std::string> out;
  std::string rest = text;
  while (!rest.empty() && static_cast<int>(out.size()) < max_lines) {
    const std::string lead = out.empty() ? "" : indent;
    const std::size_t room = static_cast<std::size_t>(std::max(1, width - static_cast<int>(lead.size())));
    if (rest.size() <= room) {
      out.push_back(lead + rest);
      break;
    }
    std::size_t cut = rest.rfind(' ', room);
    if (cut == std::string::npos || cut == 0) cut = room;
    if (static_cast<int>(out.size()) == max_lines - 1) {  // the last line allowed: say that text remains
      cut = rest.rfind(' ', room > 4 ? room - 4 : room);
      if (cut == std::string::npos || cut == 0) cut = room > 4 ? room - 4 : room;
      out.push_back(lead + rest.substr(0, cut) + " ...");
      break;
    }
    out.push_back(lead + rest.substr(0, cut));
    rest = rest.substr(cut + (rest[cut] == ' ' ? 1 : 0));
  }
  return out;
}

std::vector<std::string> coverage_map(const SessionSnapshot& s) {
  auto band = [&](int b) {
    std::string row = fmt::format("{:<7} ", kBandName[b]);
    for (int k = 0; k < kBandCount[b]; ++k) {
      const int c = s.mag_cells[static_cast<std::size_t>(kBandFirst[b] + k)];
      row += c >= 3 ? '#' : c > 0 ? '+' : '.';
    }
    return row;
  };
  // The caps are one cell each: beside their neighbour band, so that 4 rows hold all 100.
  return {band(0) + "   " + band(1), band(2), band(3), band(4) + "   " + band(5)};
}

std::vector<Row> layout(const SessionSnapshot& s, const std::string& where, const std::string& prompt, int width, int height) {
  Builder b{std::max(width, 20), {}};
  header_rows(s, where, b);
  const bool mag_phase = s.phase == SessionPhase::kMag || s.phase == SessionPhase::kFinished;
  if (mag_phase) {
    mag_rows(s, b, s.phase == SessionPhase::kMag);
  } else {
    accel_rows(s, b, s.phase == SessionPhase::kAccel);
  }
  fit_rows(s, b);
  // Keep the rows of the lowest priorities that fit, in their order; the key line is last.
  const std::size_t room = static_cast<std::size_t>(std::max(1, height - 1));
  std::vector<int> prio;
  for (const Row& r : b.rows) prio.push_back(r.priority);
  std::sort(prio.begin(), prio.end());
  const int cut = b.rows.size() > room ? prio[room - 1] : 1 << 20;
  std::size_t at_cut = 0;
  for (std::size_t i = 0; i < room && i < prio.size(); ++i) at_cut += prio[i] == cut ? 1 : 0;
  std::vector<Row> out;
  for (const Row& r : b.rows) {
    if (r.priority > cut) continue;
    if (r.priority == cut) {
      if (at_cut == 0) continue;
      --at_cut;
    }
    out.push_back(r);
  }
  out.resize(std::min(out.size(), room));
  while (out.size() < room) out.push_back(Row{{{"", Style::kNormal}}, 0});
  out.push_back(Row{{{prompt.empty() ? std::string(" Tab phase  a accept  d drop point  s save  w write vehicle  r restore  q quit")
                                     : " " + prompt,
                      Style::kBar}},
                    0});
  // No row wider than the screen.
  for (Row& r : out) {
    int left = width - 1;
    for (Segment& p : r.parts) {
      if (static_cast<int>(p.text.size()) > left) p.text.resize(static_cast<std::size_t>(std::max(0, left)));
      left -= static_cast<int>(p.text.size());
    }
  }
  return out;
}

}  // namespace imucal::tui

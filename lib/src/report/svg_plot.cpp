#include "report/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>

namespace imucal {

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::vector<double> nice_ticks(double lo, double hi, int n) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {lo};
  const double raw = (hi - lo) / std::max(1, n);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) t.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  return t;
}

SvgPlot::SvgPlot(std::string title, std::string x_label, std::string y_label, int width, int height)
    : title_(std::move(title)), xl_(std::move(x_label)), yl_(std::move(y_label)), w_(width), h_(height) {}

void SvgPlot::line(const std::vector<double>& x, const std::vector<double>& y, const std::string& label, const std::string& color) {
  series_.push_back({Series::kLine, x, y, {}, label, color});
}
void SvgPlot::points(const std::vector<double>& x, const std::vector<double>& y, const std::string& label, const std::string& color) {
  series_.push_back({Series::kPoints, x, y, {}, label, color});
}
void SvgPlot::bands(const std::vector<std::pair<double, double>>& r, const std::string& label, const std::string& color) {
  series_.push_back({Series::kBands, {}, {}, r, label, color});
}
void SvgPlot::hline(double y, const std::string& label, const std::string& color) {
  series_.push_back({Series::kHLine, {}, {y}, {}, label, color});
}

namespace {
std::string num(double v) { return fmt::format("{:.1f}", v); }
std::string tick_label(double v) { return fmt::format("{:g}", v); }

// The title in lines that fit `width_px` (13 px bold: about 7.5 px a character); one long line
// was cut off at the plot's edge.
std::vector<std::string> title_lines(const std::string& title, double width_px) {
  const std::size_t room = static_cast<std::size_t>(std::max(20.0, width_px / 7.5));
  std::vector<std::string> lines;
  std::string rest = title;
  while (rest.size() > room) {
    std::size_t cut = rest.rfind(' ', room);
    if (cut == std::string::npos || cut == 0) cut = room;
    lines.push_back(rest.substr(0, cut));
    rest = rest.substr(cut + (rest[cut] == ' ' ? 1 : 0));
  }
  lines.push_back(rest);
  return lines;
}
}  // namespace

std::string SvgPlot::render(const std::string& id) const {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto ty = [&](double v) { return y_log_ ? std::log10(std::max(v, 1e-300)) : v; };
  for (const Series& s : series_) {
    for (double v : s.x)
      if (std::isfinite(v)) x0 = std::min(x0, v), x1 = std::max(x1, v);
    for (double v : s.y)
      if (std::isfinite(ty(v))) y0 = std::min(y0, ty(v)), y1 = std::max(y1, ty(v));
    for (const auto& [a, b] : s.ranges) x0 = std::min(x0, a), x1 = std::max(x1, b);
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1;
  // Less than a decade: a log axis would have no labelled ticks worth reading.
  if (y_log_ && std::isfinite(y0) && y1 - y0 < 1) {
    SvgPlot lin = *this;
    lin.y_log_ = false;
    return lin.render(id);
  }
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y0 -= 0.5, y1 += 0.5;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad, y1 += pad;
  // The legend sits between the title and the plot, in rows, so that it never covers data.
  struct Key {
    const Series* s;
    double x;
    int row;
  };
  std::vector<Key> keys;
  {
    double lx = 84;
    int row = 0;
    for (const Series& se : series_) {
      if (se.label.empty()) continue;
      const double wk = 24 + 6.5 * static_cast<double>(se.label.size());
      if (lx + wk > w_ - 20 && lx > 84) lx = 84, ++row;
      keys.push_back({&se, lx, row});
      lx += wk;
    }
  }
  const int legend_rows = keys.empty() ? 0 : keys.back().row + 1;
  const std::vector<std::string> title = title_lines(title_, w_ - 84.0 - 20.0);
  const double title_extra = 16.0 * static_cast<double>(title.size() - 1);  // lines below the first
  const double L = 84, R = 20, T = 34 + title_extra + 16.0 * legend_rows, B = 48;  // margins, px
  const double pw = w_ - L - R, ph = h_ - T - B;
  auto X = [&](double v) { return L + (v - x0) / (x1 - x0) * pw; };
  auto Y = [&](double v) { return T + (1 - (ty(v) - y0) / (y1 - y0)) * ph; };
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-figure=\"" + xml_escape(id) +
                  "\" viewBox=\"0 0 " + std::to_string(w_) + " " + std::to_string(h_) + "\" width=\"100%\" role=\"img\">\n";
  s += "<title>" + xml_escape(title_) + "</title>\n";
  for (std::size_t i = 0; i < title.size(); ++i)
    s += "<text x=\"" + num(L) + "\" y=\"" + num(20 + 16.0 * static_cast<double>(i)) + "\" class=\"plot-title\">" + xml_escape(title[i]) +
         "</text>\n";
  s += "<rect x=\"" + num(L) + "\" y=\"" + num(T) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) + "\" class=\"frame\"/>\n";
  // Bands first, under everything.
  for (const Series& se : series_) {
    if (se.kind != Series::kBands) continue;
    for (const auto& [a, b] : se.ranges) {
      s += "<rect class=\"interval\" x=\"" + num(X(a)) + "\" y=\"" + num(T) + "\" width=\"" + num(std::max(1.0, X(b) - X(a))) +
           "\" height=\"" + num(ph) + "\" fill=\"" + se.color + "\" fill-opacity=\"0.18\"/>\n";
    }
  }
  // Ticks and grid.
  std::vector<double> xt = nice_ticks(x0, x1);
  if (x_integer_) {
    // Whole numbers: the 1-2-5 step, at least 1.
    const double step = std::max(1.0, xt.size() > 1 ? std::round(xt[1] - xt[0]) : 1.0);
    xt.clear();
    for (double v = std::ceil(x0); v <= x1 + 1e-9; v += step) xt.push_back(v);
  }
  for (double v : xt) {
    s += "<line class=\"grid\" x1=\"" + num(X(v)) + "\" x2=\"" + num(X(v)) + "\" y1=\"" + num(T) + "\" y2=\"" + num(T + ph) + "\"/>";
    s += "<text class=\"tick\" x=\"" + num(X(v)) + "\" y=\"" + num(T + ph + 16) + "\" text-anchor=\"middle\">" + tick_label(v) + "</text>\n";
  }
  std::vector<double> yt = nice_ticks(y0, y1);
  if (y_log_) {
    // Whole decades (1, 0.1, 0.01, 1e-05): a half-decade step read 0.0316228.
    const double step = std::max(1.0, yt.size() > 1 ? std::round(yt[1] - yt[0]) : 1.0);
    yt.clear();
    for (double v = std::ceil(y0); v <= y1 + 1e-9; v += step) yt.push_back(v);
  }
  for (double v : yt) {
    const double yv = y_log_ ? std::pow(10.0, v) : v;
    s += "<line class=\"grid\" x1=\"" + num(L) + "\" x2=\"" + num(L + pw) + "\" y1=\"" + num(Y(yv)) + "\" y2=\"" + num(Y(yv)) + "\"/>";
    s += "<text class=\"tick\" x=\"" + num(L - 6) + "\" y=\"" + num(Y(yv) + 4) + "\" text-anchor=\"end\">" + tick_label(yv) + "</text>\n";
  }
  s += "<text class=\"axis-label\" x=\"" + num(L + pw / 2) + "\" y=\"" + num(h_ - 10.0) + "\" text-anchor=\"middle\">" + xml_escape(xl_) + "</text>\n";
  s += "<text class=\"axis-label\" transform=\"translate(16," + num(T + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + xml_escape(yl_) + "</text>\n";
  // Data.
  for (const Series& se : series_) {
    if (se.kind == Series::kLine) {
      std::string pts;
      for (std::size_t i = 0; i < se.x.size() && i < se.y.size(); ++i)
        if (std::isfinite(se.x[i]) && std::isfinite(ty(se.y[i]))) pts += num(X(se.x[i])) + "," + num(Y(se.y[i])) + " ";
      s += "<polyline class=\"series\" fill=\"none\" stroke=\"" + se.color + "\" stroke-width=\"1.2\" points=\"" + pts + "\"/>\n";
    } else if (se.kind == Series::kPoints) {
      for (std::size_t i = 0; i < se.x.size() && i < se.y.size(); ++i)
        s += "<circle class=\"mark\" cx=\"" + num(X(se.x[i])) + "\" cy=\"" + num(Y(se.y[i])) + "\" r=\"3.5\" fill=\"" + se.color + "\"/>";
      s += "\n";
    } else if (se.kind == Series::kHLine) {
      s += "<line class=\"reference\" x1=\"" + num(L) + "\" x2=\"" + num(L + pw) + "\" y1=\"" + num(Y(se.y[0])) + "\" y2=\"" +
           num(Y(se.y[0])) + "\" stroke=\"" + se.color + "\" stroke-dasharray=\"4 3\"/>\n";
    }
  }
  // Legend, above the frame.
  for (const Key& k : keys) {
    const double ky = 26 + title_extra + 16.0 * k.row;
    s += "<rect class=\"legend-key\" x=\"" + num(k.x) + "\" y=\"" + num(ky) + "\" width=\"10\" height=\"10\" fill=\"" + k.s->color + "\"/>";
    s += "<text class=\"legend\" x=\"" + num(k.x + 14) + "\" y=\"" + num(ky + 9) + "\">" + xml_escape(k.s->label) + "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace imucal

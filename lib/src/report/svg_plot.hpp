#pragma once
/// @file svg_plot.hpp
/// A small SVG plotting module for the HTML report: line and point series, shaded intervals,
/// "nice" 1-2-5 ticks, axis labels with units and a legend. No scripts, no external fonts.

#include <string>
#include <vector>

#include "imucal/export.hpp"

namespace imucal {

class IMUCAL_EXPORT SvgPlot {
 public:
  SvgPlot(std::string title, std::string x_label, std::string y_label, int width = 760, int height = 300);
  /// A polyline (x, y in data units). `css_class` names it for tests ("series").
  void line(const std::vector<double>& x, const std::vector<double>& y, const std::string& label, const std::string& color);
  /// One circle per point (class "mark").
  void points(const std::vector<double>& x, const std::vector<double>& y, const std::string& label, const std::string& color);
  /// Shaded x-intervals (class "interval").
  void bands(const std::vector<std::pair<double, double>>& x_ranges, const std::string& label, const std::string& color);
  /// A horizontal reference line.
  void hline(double y, const std::string& label, const std::string& color);
  void set_y_log(bool on) { y_log_ = on; }
  /// Ticks on whole numbers only (iterations, point numbers).
  void set_x_integer(bool on) { x_integer_ = on; }
  /// The figure as an <svg> element; `figure_id` goes into data-figure.
  std::string render(const std::string& figure_id) const;

 private:
  struct Series {
    enum Kind { kLine, kPoints, kBands, kHLine } kind;
    std::vector<double> x, y;
    std::vector<std::pair<double, double>> ranges;
    std::string label, color;
  };
  std::string title_, xl_, yl_;
  int w_, h_;
  bool y_log_ = false;
  bool x_integer_ = false;
  std::vector<Series> series_;
};

/// 1-2-5 tick values covering [lo, hi] with about `n` ticks.
IMUCAL_EXPORT std::vector<double> nice_ticks(double lo, double hi, int n = 6);
/// Escapes text for HTML/SVG.
IMUCAL_EXPORT std::string xml_escape(const std::string& s);

}  // namespace imucal

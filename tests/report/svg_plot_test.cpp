// The report's figures: a long title wraps instead of being cut at the plot's edge, a log axis
// is labelled at whole decades (not 0.0316228), an empty table of refused holds says "none".
#include <gtest/gtest.h>

#include <regex>

#include "imucal/imucal.hpp"
#include "report/svg_plot.hpp"

namespace imucal {
namespace {

std::vector<std::string> texts(const std::string& svg, const std::string& cls) {
  std::vector<std::string> out;
  const std::regex re("<text[^>]*class=\"" + cls + "\"[^>]*>([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it) out.push_back((*it)[1]);
  return out;
}

TEST(SvgPlot, LongTitleWrapsWithinTheFigure) {
  const std::string title = "Objective against iterations (ceres_lm): final cost 0.00123456, log axis (the final iteration is 0 and not drawn)";
  SvgPlot p(title, "iteration", "cost");
  p.points({0, 1, 2}, {1, 2, 3}, "relative excess cost", "#000");
  const std::vector<std::string> lines = texts(p.render("t"), "plot-title");
  ASSERT_GE(lines.size(), 2u);
  std::string joined;
  for (const std::string& l : lines) {
    EXPECT_LE(7.5 * static_cast<double>(l.size()), 760 - 84 - 20) << l;
    joined += (joined.empty() ? "" : " ") + l;
  }
  EXPECT_EQ(joined, title);
}

TEST(SvgPlot, LogAxisTicksAreWholeDecades) {
  SvgPlot p("cost", "iteration", "(cost - final) / final");
  p.set_y_log(true);
  p.points({0, 1, 2, 3, 4}, {1, 0.1, 0.03, 0.001, 1e-4}, "", "#000");
  const std::string svg = p.render("t");
  std::vector<std::string> y;
  const std::regex re("<text class=\"tick\"[^>]*text-anchor=\"end\">([^<]*)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it) y.push_back((*it)[1]);
  ASSERT_GE(y.size(), 2u);
  for (const std::string& t : y) {
    const double v = std::stod(t);
    EXPECT_NEAR(std::log10(v), std::round(std::log10(v)), 1e-9) << t;  // 0.0316228 was a half decade
  }
}

TEST(HtmlReport, AnEmptyTableOfRefusedHoldsSaysNone) {
  InputResult r;
  r.input = "few.csv";
  SensorFailure f;
  f.sensor = SensorId{SensorKind::kAccel, 0};
  f.error = Error{ErrorCode::kInsufficientData, "diag_k needs at least 7 points"};
  f.detection = StaticDetection{};
  f.detection->intervals.push_back(StaticInterval{});
  r.failures.push_back(f);
  const std::string html = html_report(r);
  const std::size_t at = html.find("<h3>Refused as holds</h3>");
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(html.substr(at + 25, 24), "<p class=\"none\">none</p>") << html.substr(at, 120);
  EXPECT_NE(html.find("<tr class=\"hold\">"), std::string::npos);  // the holds found keep their table
}

}  // namespace
}  // namespace imucal

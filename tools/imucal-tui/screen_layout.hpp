#pragma once
// What the screen shows, as rows of text, for a given size (no curses here, so that tests can
// check it): what matters most first, long lines wrapped, rows that do not fit dropped by
// priority (events first), the key line last.

#include <string>
#include <vector>

#include "imucal/session.hpp"

namespace imucal::tui {

enum class Style { kNormal, kBar, kBold, kBad, kGood, kWarn, kUnder };

struct Segment {
  std::string text;
  Style style = Style::kNormal;
};

struct Row {
  std::vector<Segment> parts;
  int priority = 0;  // 0 kept first; higher dropped first when the screen is short
  std::string text() const;
};

/// The rows of the screen, `height` of them at most and none wider than `width` - 1.
std::vector<Row> layout(const SessionSnapshot& s, const std::string& where, const std::string& prompt, int width, int height);

/// `text` broken at spaces into lines of at most `width` columns; continuation lines start with
/// `indent`; at most `max_lines` (the last one ends in "..." if text remains).
std::vector<std::string> wrap(const std::string& text, int width, const std::string& indent, int max_lines);

/// The coverage map as text: MotionCal's bands north first, the one-cell caps beside their
/// neighbours; '#' for a cell with 3+ points, '+' 1-2, '.' none.
std::vector<std::string> coverage_map(const SessionSnapshot& s);

}  // namespace imucal::tui

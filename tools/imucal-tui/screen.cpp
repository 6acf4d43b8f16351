#include "screen.hpp"
#include "screen_layout.hpp"

#include <curses.h>

#include <algorithm>
#include <fmt/format.h>
#include <vector>

namespace imucal::tui {
std::string coverage_rows(const SessionSnapshot& s, int width) {
  std::string out;
  for (const std::string& r : coverage_map(s)) out += r.substr(0, static_cast<std::size_t>(std::max(0, width))) + "\n";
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

namespace {

attr_t attr(Style st, bool colour_) {
  switch (st) {
    case Style::kBar: return A_REVERSE;
    case Style::kBold: return A_BOLD;
    case Style::kBad: return colour_ ? COLOR_PAIR(2) | A_BOLD : A_BOLD;
    case Style::kGood: return colour_ ? COLOR_PAIR(1) | A_BOLD : A_BOLD;
    case Style::kWarn: return colour_ ? COLOR_PAIR(3) : A_NORMAL;
    case Style::kUnder: return A_UNDERLINE;
    case Style::kNormal: break;
  }
  return A_NORMAL;
}

}  // namespace

void Screen::draw(const SessionSnapshot& s, const std::string& where, const std::string& prompt) {
  erase();
  const std::vector<Row> rows = layout(s, where, prompt, COLS, LINES);
  for (std::size_t y = 0; y < rows.size() && static_cast<int>(y) < LINES; ++y) {
    // The key line always at the bottom, whatever the height.
    move(y + 1 == rows.size() ? LINES - 1 : static_cast<int>(y), 0);
    for (const Segment& p : rows[y].parts) {
      const attr_t a = attr(p.style, colour_);
      attron(a);
      addnstr(p.text.c_str(), std::max(0, COLS - getcurx(stdscr) - 1));
      attroff(a);
    }
  }
  refresh();
}


}  // namespace imucal::tui

#pragma once
// The ncurses screen: draws a SessionSnapshot, nothing else (the session owns the state).

#include <string>

#include "imucal/session.hpp"
#include "screen_layout.hpp"

namespace imucal::tui {

class Screen {
 public:
  Screen();   // initscr, raw keys, no echo, colour if the terminal has it
  ~Screen();  // endwin
  Screen(const Screen&) = delete;
  Screen& operator=(const Screen&) = delete;
  /// Redraws everything (also after a resize). `where`: the port or file; `prompt`: a question
  /// or message on the key line, replacing the key help when not empty.
  void draw(const SessionSnapshot& s, const std::string& where, const std::string& prompt);
  /// A key, or -1 when none is waiting.
  int key();

 private:
  bool colour_ = false;
};

/// The coverage map rows as text (coverage_map(), one per line, cut to `width`).
std::string coverage_rows(const SessionSnapshot& s, int width);

}  // namespace imucal::tui

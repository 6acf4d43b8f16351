#pragma once
// Bytes of the simulator's log writers: little-endian fields, fixed-width text, DataFlash
// messages (each after FMT describing FMT itself, as ArduPilot writes it) and ULog messages
// (header, flag bits, then typed messages).
#include <cstdint>
#include <string>

namespace imucal::sim {

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}

inline void put_text(std::string& s, const std::string& text, std::size_t width) {
  std::string t = text.substr(0, width);
  t.resize(width, '\0');
  s += t;
}

class DataflashOut {
 public:
  DataflashOut() { fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"); }
  void fmt(std::uint8_t type, std::uint8_t len, const std::string& name, const std::string& format, const std::string& cols) {
    std::string p;
    put(p, type), put(p, len);
    put_text(p, name, 4), put_text(p, format, 16), put_text(p, cols, 64);
    msg(128, p);
  }
  void msg(std::uint8_t type, const std::string& payload) {
    s_ += "\xA3\x95";
    s_.push_back(static_cast<char>(type));
    s_ += payload;
  }
  std::string& bytes() { return s_; }

 private:
  std::string s_;
};

// A ULog: the header and an empty flag-bits message, then messages of one type byte each.
class UlogOut {
 public:
  UlogOut() {
    s_.assign("\x55\x4c\x6f\x67\x01\x12\x35\x01", 8);
    put<std::uint64_t>(s_, 0);
    msg('B', std::string(40, '\0'));
  }
  void msg(char type, const std::string& p) {
    put<std::uint16_t>(s_, static_cast<std::uint16_t>(p.size()));
    s_.push_back(type);
    s_ += p;
  }
  void key_value(char type, const std::string& key, const std::string& value) {
    std::string p(1, static_cast<char>(key.size()));
    msg(type, p + key + value);
  }
  template <class T>
  void param(const std::string& type, const std::string& name, T v) {
    std::string b;
    put(b, v);
    key_value('P', type + " " + name, b);
  }
  std::string& bytes() { return s_; }

 private:
  std::string s_;
};

}  // namespace imucal::sim

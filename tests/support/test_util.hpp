#pragma once
// Helpers shared by the tests.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "imucal/imucal.hpp"

namespace imucal::test {

inline std::string tmp_path(const std::string& name) { return std::string(IMUCAL_TEST_TMP) + "/" + name; }

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

inline bool shared_data_present() { return std::filesystem::exists(IMUCAL_SHARED_DATA); }

/// Runs a shell command; returns its exit status and puts stdout+stderr in *out.
inline int run(const std::string& cmd, std::string* out) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  out->clear();
  while (std::fgets(buf, sizeof buf, p) != nullptr) *out += buf;
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace imucal::test

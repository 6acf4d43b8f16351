// NOAA's WMM.COF text (WMM degree 12, WMMHR degree 133) to GeographicLib's NAME.wmm + NAME.wmm.cof.

#include <fmt/format.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <vector>

#include "imucal/field_model.hpp"

namespace imucal {

namespace {

constexpr int kMaxDegree = 133;  // WMMHR-2025

// Coefficients of degree 0..N in GeographicLib's column-major order (m outer, n inner).
struct Triangle {
  int N = 0;
  std::vector<double> c;  // (N+1)², indexed n·(N+1)+m
  explicit Triangle(int n) : N(n), c(static_cast<std::size_t>((n + 1) * (n + 1)), 0.0) {}
  double& at(int n, int m) { return c[static_cast<std::size_t>(n * (N + 1) + m)]; }
};

void put_set(std::string* cof, Triangle& C, Triangle& S, int N) {
  auto put_i32 = [&](std::int32_t v) { cof->append(reinterpret_cast<const char*>(&v), 4); };
  auto put_d = [&](double v) { cof->append(reinterpret_cast<const char*>(&v), 8); };
  put_i32(N);
  put_i32(N);
  for (int m = 0; m <= N; ++m)
    for (int n = m; n <= N; ++n) put_d(C.at(n, m));
  for (int m = 1; m <= N; ++m)
    for (int n = m; n <= N; ++n) put_d(S.at(n, m));
}

// "WMM-2015v2" -> "World Magnetic Model 2015v2", "WMMHR-2025" -> "World Magnetic Model High Resolution 2025".
std::string description(const std::string& model) {
  const auto dash = model.find('-');
  const std::string tail = dash == std::string::npos ? model : model.substr(dash + 1);
  return std::string("World Magnetic Model ") + (model.rfind("WMMHR", 0) == 0 ? "High Resolution " : "") + tail;
}

}  // namespace

Expected<void> convert_wmm_cof(const std::string& text, const std::string& name, std::string* wmm, std::string* cof) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) return make_error(ErrorCode::kFormat, "WMM.COF: empty");
  double epoch = 0;
  char model[64] = {}, release[32] = {};
  if (std::sscanf(line.c_str(), "%lf %63s %31s", &epoch, model, release) != 3 || epoch < 1900)
    return make_error(ErrorCode::kFormat, "WMM.COF line 1: expected 'epoch name release-date', got \"" + line + "\"");
  Triangle g(kMaxDegree), h(kMaxDegree), gd(kMaxDegree), hd(kMaxDegree);
  std::vector<char> seen(static_cast<std::size_t>((kMaxDegree + 1) * (kMaxDegree + 1)), 0);
  int line_no = 1, rows = 0, N = 0, N_sv = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("9999", 0) == 0) break;
    int n = 0, m = 0;
    double a = 0, b = 0, c = 0, d = 0;
    if (std::sscanf(line.c_str(), "%d %d %lf %lf %lf %lf", &n, &m, &a, &b, &c, &d) != 6 || n < 1 || n > kMaxDegree || m < 0 || m > n)
      return make_error(ErrorCode::kFormat, "WMM.COF line " + std::to_string(line_no) + ": expected 'n m g h gdot hdot' with 1 <= n <= " +
                                                std::to_string(kMaxDegree) + ", 0 <= m <= n");
    char& s = seen[static_cast<std::size_t>(n * (kMaxDegree + 1) + m)];
    if (s) return make_error(ErrorCode::kFormat, fmt::format("WMM.COF line {}: n {} m {} given twice", line_no, n, m));
    s = 1;
    g.at(n, m) = a, h.at(n, m) = b, gd.at(n, m) = c, hd.at(n, m) = d;
    N = std::max(N, n);
    if (c != 0 || d != 0) N_sv = std::max(N_sv, n);  // WMMHR's secular variation stops at degree 15
    ++rows;
  }
  if (N < 1 || rows != N * (N + 3) / 2)
    return make_error(ErrorCode::kFormat, fmt::format("WMM.COF: expected {} coefficient rows for degree {}, got {}", N * (N + 3) / 2, N, rows));
  if (N_sv == 0) N_sv = N;
  // Release date MM/DD/YYYY → YYYY-MM-DD.
  int rm = 0, rd = 0, ry = 0;
  std::string rel = release;
  if (std::sscanf(release, "%d/%d/%d", &rm, &rd, &ry) == 3) rel = fmt::format("{:04d}-{:02d}-{:02d}", ry, rm, rd);
  std::string id = name;
  for (char& ch : id) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  id = (id + "AAAAAAAA").substr(0, 7) + "A";  // exactly 8 characters
  *wmm = fmt::format("WMMF-2\n# Converted by imucal from NOAA's {} coefficient file (public domain).\n"
                     "Name {}\nDescription {}\nReleaseDate {}\nRadius 6371200\nNumModels 1\n"
                     "NumConstants 0\nEpoch {:g}\nDeltaEpoch 1\nMinTime {:g}\nMaxTime {:g}\nMinHeight -1000\n"
                     "MaxHeight 850000\nNormalization schmidt\nByteOrder little\nType linear\nID {}\n",
                     static_cast<const char*>(model), name, description(model), rel, epoch, epoch, epoch + 5, id);
  cof->clear();
  cof->append(id);
  // Triangles of the model's own degree (GeographicLib reads N and M per set).
  auto trim = [](Triangle& t, int n) {
    Triangle r(n);
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= i; ++j) r.at(i, j) = t.at(i, j);
    return r;
  };
  Triangle g0 = trim(g, N), h0 = trim(h, N), g1 = trim(gd, N_sv), h1 = trim(hd, N_sv);
  put_set(cof, g0, h0, N);
  put_set(cof, g1, h1, N_sv);
  return {};
}

}  // namespace imucal

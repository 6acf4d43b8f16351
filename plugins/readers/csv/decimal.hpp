#pragma once
// A decimal number as CSV rows write it ("-0.000460", "0.0511657", "1.5e-3"), read with the
// exact fast path of Clinger (1990): a mantissa below 2^53 and a power of ten up to 10^22 are
// both exact doubles, so one IEEE multiply or divide gives the correctly rounded value, the
// same bits std::from_chars gives. Anything else (more digits, a larger exponent, inf, nan,
// hex) is handed to std::from_chars, so the result is from_chars' in every case; only the
// common case is quicker (libstdc++'s from_chars was the largest cost of reading a CSV).
#include <charconv>
#include <cstdint>
#include <system_error>

namespace imucal::csv {

inline std::from_chars_result parse_decimal(const char* p, const char* end, double* out) {
  static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                        1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* const start = p;
  const bool neg = p < end && *p == '-';
  if (neg) ++p;
  std::uint64_t m = 0;
  int digits = 0, frac = 0;
  const char* q = p;
  while (q < end && static_cast<unsigned>(*q - '0') < 10) m = m * 10 + static_cast<unsigned>(*q++ - '0');
  digits = static_cast<int>(q - p);
  if (q < end && *q == '.') {
    const char* f = ++q;
    while (q < end && static_cast<unsigned>(*q - '0') < 10) m = m * 10 + static_cast<unsigned>(*q++ - '0');
    frac = static_cast<int>(q - f);
    digits += frac;
  }
  int e10 = -frac;
  if (q < end && (*q == 'e' || *q == 'E')) {
    const char* x = q + 1;
    const bool eneg = x < end && *x == '-';
    if (x < end && (*x == '-' || *x == '+')) ++x;
    const char* xd = x;
    int e = 0;
    while (x < end && static_cast<unsigned>(*x - '0') < 10 && x - xd < 4) e = e * 10 + (*x++ - '0');
    if (x == xd || (x < end && static_cast<unsigned>(*x - '0') < 10)) return std::from_chars(start, end, *out);
    e10 += eneg ? -e : e;
    q = x;
  }
  // 19 digits always fit in 64 bits; the fast path needs m <= 2^53 as well.
  if (digits == 0 || digits > 19 || m > (std::uint64_t{1} << 53) || e10 < -22 || e10 > 22)
    return std::from_chars(start, end, *out);
  double v = static_cast<double>(m);
  v = e10 < 0 ? v / kPow10[-e10] : v * kPow10[e10];
  *out = neg ? -v : v;
  return {q, std::errc()};
}

}  // namespace imucal::csv

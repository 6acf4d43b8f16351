#pragma once
// A decimal number as CSV rows write it ("-0.000460", "0.0511657", "1.5e-3"), read with the
// exact fast path of Clinger (1990): a mantissa below 2^53 and a power of ten up to 10^22 are
// both exact doubles, so one IEEE multiply or divide gives the correctly rounded value, the
// same bits std::from_chars gives. Anything else (more digits, a larger exponent, inf, nan,
// hex) is handed to std::from_chars, so the result is from_chars' in every case; only the
// common case is quicker (libstdc++'s from_chars was the largest cost of reading a CSV).
#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <system_error>

namespace imucal::csv {

// Appends the run of decimal digits at q to m (m·10 + d per digit, modulo 2^64 as the plain
// loop would) and returns its end. Eight bytes at a time where eight can be read: the digits
// are the bytes before the first one outside '0'..'9', and up to eight of them are combined by
// three multiplies (pairs, then quads, then the eight: the SWAR method), the same integer the
// loop gives.
inline const char* append_digits(const char* q, const char* end, std::uint64_t* m) {
  constexpr std::uint64_t kOnes = 0x0101010101010101ull, kHigh = 0x8080808080808080ull;
  static constexpr std::uint64_t kPow10[9] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};
  std::uint64_t acc = *m;
  while (std::endian::native == std::endian::little && end - q >= 8) {
    std::uint64_t x;
    std::memcpy(&x, q, 8);
    const std::uint64_t t = x - kOnes * '0';  // bytes before the first non-digit: their digit values
    const std::uint64_t non_digit = ((t + kOnes * 0x76) | t) & kHigh;  // a byte >= 10 (the lowest is exact)
    const int n = non_digit == 0 ? 8 : std::countr_zero(non_digit) >> 3;
    if (n == 0) break;
    // The n digits into the top n bytes (zeros before them are leading zero digits).
    std::uint64_t d = n == 8 ? t : (t << (8 * (8 - n)));
    d = ((d & 0x0F0F0F0F0F0F0F0Full) * 2561) >> 8;              // byte pairs: 10·a + b
    d = ((d & 0x00FF00FF00FF00FFull) * 6553601) >> 16;          // pairs of pairs: 100·ab + cd
    d = ((d & 0x0000FFFF0000FFFFull) * 42949672960001ull) >> 32;  // 10000·abcd + efgh
    acc = acc * kPow10[n] + d;
    q += n;
    if (n < 8) {
      *m = acc;
      return q;
    }
  }
  while (q < end && static_cast<unsigned>(*q - '0') < 10) acc = acc * 10 + static_cast<unsigned>(*q++ - '0');
  *m = acc;
  return q;
}

inline std::from_chars_result parse_decimal(const char* p, const char* end, double* out) {
  static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                        1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* const start = p;
  const bool neg = p < end && *p == '-';
  if (neg) ++p;
  std::uint64_t m = 0;
  int digits = 0, frac = 0;
  const char* q = p;
  q = append_digits(q, end, &m);
  digits = static_cast<int>(q - p);
  if (q < end && *q == '.') {
    const char* f = ++q;
    q = append_digits(q, end, &m);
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

// GPS week/time of week to UTC; UTC to a fractional year.

#include "imucal/gps_time.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <fmt/format.h>

namespace imucal {

namespace {

constexpr std::int64_t kDay_s = 86400;
constexpr std::int64_t kWeek_s = 7 * kDay_s;

// Days since 1970-01-01 of a proleptic Gregorian date (March-based years, so the leap day
// ends the year).
constexpr std::int64_t days_from_civil(std::int64_t y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const std::int64_t yoe = y - era * 400;
  const std::int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const std::int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

struct Civil {
  std::int64_t y;
  int m, d;
};

Civil civil_from_days(std::int64_t z) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const std::int64_t doe = z - era * 146097;
  const std::int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const std::int64_t mp = (5 * doy + 2) / 153;
  const int d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  const int m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  return Civil{yoe + era * 400 + (m <= 2 ? 1 : 0), m, d};
}

std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a / b - ((a % b != 0) && ((a < 0) != (b < 0)) ? 1 : 0); }

// UTC dates from which GPS time led UTC by one more second (IERS Bulletin C; none since 2017).
constexpr std::array<std::array<int, 2>, 18> kLeaps{{{1981, 7}, {1982, 7}, {1983, 7}, {1985, 7}, {1988, 1}, {1990, 1},
                                                     {1991, 1}, {1992, 7}, {1993, 7}, {1994, 7}, {1996, 1}, {1997, 7},
                                                     {1999, 1}, {2006, 1}, {2009, 1}, {2012, 7}, {2015, 7}, {2017, 1}}};

// The same instants in seconds since 1970, worked out once (a log asks per GPS message).
constexpr std::array<std::int64_t, kLeaps.size()> leap_starts_s() {
  std::array<std::int64_t, kLeaps.size()> s{};
  for (std::size_t i = 0; i < kLeaps.size(); ++i) s[i] = days_from_civil(kLeaps[i][0], kLeaps[i][1], 1) * kDay_s;
  return s;
}
constexpr std::array<std::int64_t, kLeaps.size()> kLeapStarts_s = leap_starts_s();

}  // namespace

int gps_minus_utc_s(std::int64_t utc_us) {
  const std::int64_t s = floor_div(utc_us, 1000000);
  int n = 0;
  for (const std::int64_t start_s : kLeapStarts_s) n += s >= start_s ? 1 : 0;
  return n;
}

std::int64_t utc_us_from_gps(double week, double ms_of_week) {
  // Week 0 is what receivers log before they know the time; 10000 weeks is beyond 2170.
  if (!(week >= 1 && week < 10000) || !(ms_of_week >= 0 && ms_of_week < kWeek_s * 1000.0)) return 0;
  constexpr std::int64_t gps_epoch_s = days_from_civil(1980, 1, 6) * kDay_s;
  const std::int64_t gps_us = (gps_epoch_s + static_cast<std::int64_t>(week) * kWeek_s) * 1000000 +
                              static_cast<std::int64_t>(std::llround(ms_of_week * 1000.0));
  // The leap seconds counted at the UTC instant itself: try the count at GPS time, then settle.
  int leap = gps_minus_utc_s(gps_us);
  leap = gps_minus_utc_s(gps_us - leap * 1000000LL);
  return gps_us - leap * 1000000LL;
}

double year_from_utc_us(std::int64_t utc_us) {
  const std::int64_t day = floor_div(utc_us, kDay_s * 1000000);
  const Civil c = civil_from_days(day);
  const std::int64_t jan1 = days_from_civil(c.y, 1, 1);
  const double days_in_year = static_cast<double>(days_from_civil(c.y + 1, 1, 1) - jan1);
  const double day_of_year = static_cast<double>(utc_us - jan1 * kDay_s * 1000000) / (kDay_s * 1e6);
  return static_cast<double>(c.y) + day_of_year / days_in_year;
}

double year_now() {
  using namespace std::chrono;
  // The middle of today (UTC): two runs of one input on one day give the same field to the bit.
  const std::int64_t now_us = duration_cast<microseconds>(system_clock::now().time_since_epoch()).count();
  const std::int64_t day_us = kDay_s * 1000000;
  return year_from_utc_us(floor_div(now_us, day_us) * day_us + day_us / 2);
}

std::string utc_text(std::int64_t utc_us) {
  const std::int64_t s = floor_div(utc_us, 1000000);
  const std::int64_t day = floor_div(s, kDay_s), sod = s - day * kDay_s;
  const Civil c = civil_from_days(day);
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", c.y, c.m, c.d, sod / 3600, sod / 60 % 60, sod % 60);
}

}  // namespace imucal

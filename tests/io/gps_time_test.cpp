// GPS week/time of week to UTC and UTC to a fractional year, against instants worked out with
// Python's datetime (GPS epoch 1980-01-06, GPS - UTC = 17 s from 2015-07-01, 18 s from 2017-01-01).
#include <gtest/gtest.h>

#include "imucal/imucal.hpp"

namespace imucal {
namespace {

TEST(GpsTime, WeekAndTimeOfWeekToUtc) {
  // apm_copter_log171.bin's first 3D fix: 2015-11-21T23:44:25.4Z.
  EXPECT_EQ(utc_us_from_gps(1871, 603882400), 1448149465400000);
  EXPECT_EQ(utc_text(utc_us_from_gps(1871, 603882400)), "2015-11-21T23:44:25Z");
  // ArduCopter 4.6's GWk/GMS: 2025-09-02T12:58:54.2Z.
  EXPECT_EQ(utc_us_from_gps(2382, 219552200), 1756817934200000);
}

TEST(GpsTime, LeapSecondsAroundTheLastOne) {
  EXPECT_EQ(utc_us_from_gps(1930, 18000), 1483228800000000);  // 2017-01-01T00:00:00Z
  EXPECT_EQ(utc_us_from_gps(1930, 16000), 1483228799000000);  // 2016-12-31T23:59:59Z
  EXPECT_EQ(gps_minus_utc_s(1483228799000000), 17);
  EXPECT_EQ(gps_minus_utc_s(1483228800000000), 18);
  EXPECT_EQ(gps_minus_utc_s(315964800000000), 0);  // 1980-01-06
}

TEST(GpsTime, NoTimeYetOrOutOfRangeGivesZero) {
  EXPECT_EQ(utc_us_from_gps(0, 1000), 0);  // receivers log week 0 before they know the time
  EXPECT_EQ(utc_us_from_gps(1871, -1), 0);
  EXPECT_EQ(utc_us_from_gps(1871, 604800000), 0);
  EXPECT_EQ(utc_us_from_gps(NAN, 1000), 0);
  EXPECT_EQ(utc_us_from_gps(1871, NAN), 0);
}

TEST(GpsTime, FractionalYear) {
  EXPECT_NEAR(year_from_utc_us(1448064000000000), 2015 + 324 / 365.0, 1e-12);  // 2015-11-21T00:00Z
  EXPECT_NEAR(year_from_utc_us(1709208000000000), 2024 + 59.5 / 366, 1e-12);   // 2024-02-29T12:00Z, a leap year
  EXPECT_EQ(date_of_year(year_from_utc_us(1448149465400000)), "2015-11-21");
  EXPECT_EQ(date_of_year(year_from_utc_us(1709208000000000)), "2024-02-29");
  EXPECT_GT(year_now(), 2024.9);
}

}  // namespace
}  // namespace imucal

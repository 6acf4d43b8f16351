// The flight fit's lookups that walk instead of search give what the searches give: the load at
// any time (rising, repeated, going back, outside the span) and the fastest turn over a window.

#include <gtest/gtest.h>

#include <array>
#include <random>

#include "fit/flight_mag_data.hpp"

using namespace imucal;

TEST(FlightLookup, LoadCursorEqualsTheSearch) {
  std::mt19937 rng(7);
  std::vector<CurrentSample> cur;
  std::int64_t t = 1000;
  for (int i = 0; i < 500; ++i) {
    t += 1 + static_cast<std::int64_t>(rng() % 200000);
    cur.push_back({t, std::uniform_real_distribution<double>(0, 40)(rng)});
  }
  detail::LoadCursor c(cur);
  double q = 0;
  for (int i = 0; i < 5000; ++i) {
    // Mostly forward in small steps, sometimes a jump forward or back, and outside the span.
    const unsigned k = rng() % 20;
    q += k == 0 ? -3e6 : k == 1 ? 4e7 : std::uniform_real_distribution<double>(0, 3e4)(rng);
    EXPECT_EQ(c.at(q), detail::current_at(cur, q)) << "query " << i << " at " << q;
  }
  detail::LoadCursor none({});
  EXPECT_EQ(none.at(5), 0.0);
}

TEST(FlightLookup, TrackRateWithAHintEqualsWithout) {
  std::mt19937 rng(3);
  std::vector<AttitudeSample> att;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 2000; ++i) {
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(std::uniform_real_distribution<double>(0, 0.2)(rng), Vec3::UnitZ()));
    att.push_back({i * 40000 + static_cast<std::int64_t>(rng() % 1000), q, "ATT"});
  }
  const detail::AttitudeTrack track(att);
  // By definition: the intervals from the one holding t0 to the one holding t1 (the first and
  // the last interval beyond the ends).
  auto brute = [&](double t0, double t1) {
    auto holding = [&](double t) {
      std::size_t i = 0;
      while (i + 1 < att.size() && static_cast<double>(att[i + 1].t_us) <= t) ++i;
      return std::min(i, att.size() - 2);
    };
    double r = 0;
    for (std::size_t i = holding(t0); i <= holding(t1); ++i)
      r = std::max(r, att[i].body_to_ned.angularDistance(att[i + 1].body_to_ned) / ((att[i + 1].t_us - att[i].t_us) * 1e-6));
    return r;
  };
  std::size_t hint = 0;
  double t = -1e6;
  for (int i = 0; i < 3000; ++i) {
    t += rng() % 25 == 0 ? -2e6 : std::uniform_real_distribution<double>(0, 4e4)(rng);
    const double w = std::uniform_real_distribution<double>(0, 6e5)(rng);
    const double want = brute(t - w, t + w);
    EXPECT_NEAR(track.max_rate_rad_s(t - w, t + w, &hint), want, 1e-12 * want) << i;
    EXPECT_NEAR(track.max_rate_rad_s(t - w, t + w), want, 1e-12 * want) << i;
  }
}

// The walking lookups the fit's passes use give what the searches give, in time order, with
// jumps back and queries outside the track.
TEST(FlightLookup, WalkingLookupsEqualTheSearches) {
  std::mt19937 rng(11);
  std::vector<AttitudeSample> att;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  std::int64_t t_att = 0;
  for (int i = 0; i < 3000; ++i) {
    // Turns of every speed, so some windows hold a fast interval and some do not.
    const double turn = rng() % 10 == 0 ? std::uniform_real_distribution<double>(0.05, 0.4)(rng) : std::uniform_real_distribution<double>(0, 0.02)(rng);
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(turn, Vec3(0.3, -0.2, 1).normalized()));
    t_att += 20000 + static_cast<std::int64_t>(rng() % 20000);
    att.push_back({t_att, q, "ATT"});
  }
  const detail::AttitudeTrack track(att);
  std::size_t at_hint = 0;
  std::array<std::size_t, 2> fast_hint{0, 0};
  int fast = 0, slow = 0;
  double t = -5e5;
  for (int i = 0; i < 20000; ++i) {
    const unsigned k = rng() % 50;
    t += k == 0 ? -3e6 : k == 1 ? 2e7 : std::uniform_real_distribution<double>(0, 3e4)(rng);
    if (t > static_cast<double>(t_att) + 1e6) t = -1e5;
    const double w = std::uniform_real_distribution<double>(0, 4e5)(rng);
    const Eigen::Quaterniond a = track.at(t, &at_hint), b = track.at(t);
    ASSERT_EQ(a.coeffs(), b.coeffs()) << "query " << i << " at " << t;
    const double rate = 2.0;
    const bool want = track.max_rate_rad_s(t - w, t + w) > rate;
    ASSERT_EQ(track.faster_than(t - w, t + w, rate, &fast_hint), want) << "query " << i << " at " << t << " ± " << w;
    (want ? fast : slow) += 1;
  }
  EXPECT_GT(fast, 1000);  // the test saw both answers often
  EXPECT_GT(slow, 1000);
}

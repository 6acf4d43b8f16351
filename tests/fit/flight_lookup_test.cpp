// The flight fit's lookups that walk instead of search give what the searches give: the load at
// any time (rising, repeated, going back, outside the span) and the fastest turn over a window.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <limits>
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

// The track looked up in place (a clean stream) or through its kept copy (repeated and
// backward times, NaN and degenerate quaternions dropped) gives, bit for bit, the slerp of the
// normalized neighbours of a brute-force filtered copy; the walking lookup equals the search.
TEST(FlightLookup, TrackAtEqualsTheFilteredSlerp) {
  for (const bool dirty : {false, true}) {
    std::mt19937 rng(dirty ? 11 : 5);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<AttitudeSample> att;
    std::int64_t t = 5000;
    for (int i = 0; i < 3000; ++i) {
      t += 1 + static_cast<std::int64_t>(rng() % 30000);
      // Not unit length: the track normalizes.
      Eigen::Quaterniond q(u(rng), u(rng), u(rng), u(rng));
      if (q.norm() < 0.6) q.coeffs() *= 0.6 / q.norm();
      std::int64_t ts = t;
      if (dirty) {
        const unsigned k = rng() % 40;
        if (k == 0) ts = att.empty() ? t : att.back().t_us;            // repeated time
        if (k == 1) ts = t - 100000;                                   // backward
        if (k == 2) q.coeffs() *= 0.1;                                 // degenerate
        if (k == 3) q.x() = std::numeric_limits<double>::quiet_NaN();  // not finite
      }
      att.push_back({ts, q, "ATT"});
    }
    std::vector<std::pair<double, Eigen::Quaterniond>> kept;
    for (const AttitudeSample& a : att) {
      if (!kept.empty() && static_cast<double>(a.t_us) <= kept.back().first) continue;
      if (!a.body_to_ned.coeffs().allFinite() || a.body_to_ned.norm() < 0.5) continue;
      kept.emplace_back(static_cast<double>(a.t_us), a.body_to_ned.normalized());
    }
    ASSERT_EQ(dirty, kept.size() < att.size());
    const detail::AttitudeTrack track(att);
    EXPECT_EQ(track.first_us(), kept.front().first);
    EXPECT_EQ(track.last_us(), kept.back().first);
    auto brute = [&](double q) {
      std::size_t i = 0;
      while (i + 2 < kept.size() && kept[i + 1].first <= q) ++i;
      const double f = std::clamp((q - kept[i].first) / (kept[i + 1].first - kept[i].first), 0.0, 1.0);
      return kept[i].second.slerp(f, kept[i + 1].second);
    };
    std::size_t hint = 0;
    double q = kept.front().first;
    for (int i = 0; i < 4000; ++i) {
      q += rng() % 30 == 0 ? -1e6 : std::uniform_real_distribution<double>(0, 3e4)(rng);
      q = std::clamp(q, track.first_us(), track.last_us());
      const Eigen::Quaterniond want = brute(q);
      EXPECT_EQ(track.at(q).coeffs(), want.coeffs()) << dirty << " query " << i << " at " << q;
      EXPECT_EQ(track.at(q, &hint).coeffs(), want.coeffs()) << dirty << " query " << i << " at " << q;
    }
  }
}

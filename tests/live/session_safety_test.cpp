// A session fed a scripted vehicle: the parameter download is bounded by time, and a
// parameter the vehicle reports as NaN is never backed up nor changed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "imucal/mavlink_messages.hpp"
#include "imucal/registry.hpp"
#include "imucal/session.hpp"

namespace imucal {
namespace {

using namespace imucal::mavlink;

std::vector<std::uint8_t> param_value(const std::string& name, float value, std::uint16_t count, std::uint16_t index) {
  std::vector<std::uint8_t> p(25, 0);
  std::memcpy(p.data(), &value, 4);
  std::memcpy(p.data() + 4, &count, 2);
  std::memcpy(p.data() + 6, &index, 2);
  std::memcpy(p.data() + 8, name.data(), std::min<std::size_t>(name.size(), 16));
  p[24] = 9;  // REAL32
  return p;
}

struct ScriptedPx4 {
  Registry reg = Registry::with_builtins();
  Session session{reg, SessionOptions{}};
  Sender vehicle{1, 1};
  std::int64_t t_us = 1000000;
  ScriptedPx4() {
    vehicle.set_version(2);
    session.poll(t_us);
    session.feed(vehicle.frame(0, heartbeat_payload(2, 12, 0x81, 0, 3)), t_us);
  }
  void send(const std::vector<std::uint8_t>& payload) { session.feed(vehicle.frame(22, payload), t_us); }
  void run_for(double s) {
    for (const std::int64_t end = t_us + static_cast<std::int64_t>(s * 1e6); t_us < end; t_us += 250000) {
      session.feed(vehicle.frame(0, heartbeat_payload(2, 12, 0x81, 0, 3)), t_us);  // the link stays up
      session.poll(t_us);
    }
  }
};

TEST(SessionSafety, ParameterDownloadIsBoundedByTimeAndSaysWhy) {
  ScriptedPx4 v;
  for (std::uint16_t i = 0; i < 70; ++i) v.send(param_value("ZZ_FILL_" + std::to_string(i), 1.0f, 65000, i));
  v.run_for(110);
  EXPECT_EQ(v.session.snapshot().phase, SessionPhase::kParameters);  // still retrying within the budget
  v.run_for(15);
  const SessionSnapshot s = v.session.snapshot();
  EXPECT_NE(s.phase, SessionPhase::kParameters);
  std::string events;
  for (const auto& e : s.events) events += e + "\n";
  EXPECT_NE(events.find("parameter download stopped after 120 s: 70 of 65000 parameters arrived (the vehicle announces "
                        "65000, more than any autopilot has)"), std::string::npos) << events;
}

TEST(SessionSafety, NanOnTheVehicleIsNeitherBackedUpNorChanged) {
  ScriptedPx4 v;
  v.send(param_value("CAL_ACC0_XOFF", 0.05f, 2, 0));
  v.send(param_value("CAL_ACC0_YOFF", -0.02f, 2, 1));
  v.send(param_value("CAL_ACC0_XOFF", std::nanf(""), 2, 65535));  // unasked, after the list
  v.run_for(1);
  auto backup = v.session.backup_text({"CAL_ACC0_XOFF", "CAL_ACC0_YOFF"});
  ASSERT_FALSE(backup);
  EXPECT_NE(backup.error().message.find("CAL_ACC0_XOFF: the vehicle reports nan"), std::string::npos) << backup.error().message;
  auto w = v.session.write_parameters({{"CAL_ACC0_XOFF", 0.1}});
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().message.find("CAL_ACC0_XOFF"), std::string::npos);
  EXPECT_TRUE(v.session.backup_text({"CAL_ACC0_YOFF"}));  // the others are fine
}

}  // namespace
}  // namespace imucal

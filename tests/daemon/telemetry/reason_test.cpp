// The one vocabulary of reasons: a name and an explanation for each, names unique and read back,
// and explanations filled in from a finding.

#include "qarm/daemon/telemetry/reason.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace qarm::daemon::telemetry {
namespace {

TEST(Reason, EveryReasonHasItsOwnNameAndAnExplanation) {
  std::set<std::string> names;
  for (int i = 0; i <= static_cast<int>(Reason::FaultCleared); ++i) {
    const auto reason = static_cast<Reason>(i);
    const std::string name(to_string(reason));
    EXPECT_FALSE(name.empty()) << i;
    EXPECT_TRUE(names.insert(name).second) << name << " twice";
    EXPECT_FALSE(explanation(reason).empty()) << name;
    ASSERT_TRUE(parse_reason(name).has_value()) << name;
    EXPECT_EQ(*parse_reason(name), reason) << name;
  }
  EXPECT_FALSE(parse_reason("no_such_reason").has_value());
}

TEST(Reason, DescribeFillsInTheFinding) {
  EXPECT_EQ(describe(Finding::of(Reason::PositionLimit, 1, 1.9, 1.5)),
            "joint 2 is at 1.9 rad, outside its limit 1.5 rad");
  EXPECT_EQ(describe(Finding::of(Reason::NonFiniteState)), "the arm reads a non-finite state");
  EXPECT_EQ(describe(Finding::of(Reason::RecoveryFailed), "no device 1209:0001"),
            "the hardware could not be recovered: no device 1209:0001");
  EXPECT_NE(describe(Finding::of(Reason::HalDeviceFault)).find("device_fault"), std::string::npos);
}

TEST(Reason, AFindingPassesOnlyWithoutAReason) {
  EXPECT_TRUE(Finding::pass().ok());
  EXPECT_FALSE(Finding::of(Reason::EncoderJump, 2, 0.2, 0.05).ok());
}

}  // namespace
}  // namespace qarm::daemon::telemetry

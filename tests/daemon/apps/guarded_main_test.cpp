#include "qarm/daemon/apps/guarded_main.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace {

using qarm::daemon::apps::guarded_main;

TEST(GuardedMain, ReturnsTheBodysStatus) {
  EXPECT_EQ(guarded_main("tool", 9, [] { return 0; }), 0);
  EXPECT_EQ(guarded_main("tool", 9, [] { return 4; }), 4);
}

TEST(GuardedMain, AnEscapingExceptionIsPrintedAndBecomesTheGivenStatus) {
  testing::internal::CaptureStderr();
  const int status = guarded_main("qarm-tool", 3, []() -> int { throw std::runtime_error("journal sink: no socket"); });
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(status, 3);
  EXPECT_EQ(err, "qarm-tool: journal sink: no socket\n");

  testing::internal::CaptureStderr();
  EXPECT_EQ(guarded_main("qarm-tool", 5, []() -> int { throw 42; }), 5);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "qarm-tool: an unknown exception ended it\n");
}

}  // namespace

// The faults libqarm_fake_hil.so plays, from fake_hil_inject and from QARM_FAKE_HIL_FAULTS, as
// the hil backend sees them through the C API: an error code, a timeout, unplug then replug,
// stale readings, an over-temperature, and the refusal of a malformed specification.

#include <string>
#include <vector>

#include "fake_hil_fixture.hpp"

namespace qarm::fake_hil {
namespace {

TEST_F(FakeHil, InjectedErrorFailsTheNextCallOrEveryCallOfItsWindow) {
  open();
  ASSERT_EQ(api().inject("error:44@now"), 0);
  BoardReading r;
  EXPECT_EQ(read(r), -44);
  EXPECT_EQ(read(r), 0) << "no duration: the one next call";
  ASSERT_EQ(api().inject("error:176@now"), 0);
  EXPECT_EQ(write(1000, 0.0), -176) << "writes too";
  EXPECT_EQ(read(r), 0);
  const double t = api().time_s();
  ASSERT_EQ(api().inject(("error:557@" + seconds(t + 0.004) + "+0.004").c_str()), 0);
  std::vector<t_error> results;
  for (int k = 0; k < 6; ++k) results.push_back(read(r));
  EXPECT_EQ(results, (std::vector<t_error>{0, 0, -557, -557, 0, 0}));
  EXPECT_NE(message(-557).find("QERR_STREAM_NOT_CONNECTED"), std::string::npos);
  ASSERT_EQ(api().inject("error:9999@now"), 0);
  EXPECT_EQ(read(r), -9999);
  EXPECT_NE(message(-9999).find("9999"), std::string::npos) << "a code without a name still has a text";
}

TEST_F(FakeHil, InjectedTimeoutLastsItsDurationWhileTheArmMovesOn) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 0.5), 0);
  ASSERT_EQ(api().inject("timeout@now+0.006"), 0);
  BoardReading r;
  const double q = api().true_position(0);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(read(r), -14) << k;
  EXPECT_NEAR(api().time_s(), 0.006, 1e-12) << "time passes during a timeout";
  EXPECT_GT(api().true_position(0), q);
  EXPECT_EQ(write(12000, 0.5), 0);
  EXPECT_EQ(read(r), 0);
  const std::string text = message(-14);
  EXPECT_NE(text.find("QERR_TIMED_OUT"), std::string::npos) << text;
  EXPECT_NE(text.find("timed out"), std::string::npos) << text;
}

TEST_F(FakeHil, UnplugFailsEveryCallUntilReplug) {
  open();
  run(3);
  ASSERT_EQ(api().inject("unplug@now"), 0);
  BoardReading r;
  EXPECT_EQ(read(r), -670);
  EXPECT_EQ(write(1000, 0.0), -670);
  EXPECT_EQ(options("j0_mode=0;"), -670);
  EXPECT_NE(message(-670).find("QERR_NO_SUCH_DEVICE"), std::string::npos);
  EXPECT_EQ(api().close(card_), -670) << "released all the same";
  t_card card = nullptr;
  EXPECT_EQ(api().open(kBoardType, "0", &card), -108);
  EXPECT_NE(message(-108).find("unplugged"), std::string::npos) << message(-108);
  ASSERT_EQ(api().inject("replug@now"), 0);
  ASSERT_EQ(api().open(kBoardType, "0", &card_), 0);
  EXPECT_EQ(read(r), 0);
  EXPECT_GT(api().time_s(), 0.006) << "the same arm, its time on";
}

TEST_F(FakeHil, ScheduledUnplugAndReplugReachAReopeningLoop) {
  setenv(kFaultsVariable, "unplug@0.01, replug@0.03", 1);
  open();
  BoardReading r;
  int reads = 0;
  while (read(r) == 0 && reads < 100) ++reads;
  EXPECT_EQ(reads, 5) << "reads at 0 .. 0.008 s";
  api().close(card_);
  card_ = nullptr;
  int attempts = 1;
  while (api().open(kBoardType, "0", &card_) != 0 && attempts < 100) ++attempts;
  ASSERT_LT(attempts, 100);
  EXPECT_GE(api().time_s(), 0.03 - 1e-9);
  EXPECT_EQ(read(r), 0);
}

TEST_F(FakeHil, StaleReadsRepeatOneSampleWhileTheArmMoves) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 1.0), 0);
  run(50);
  ASSERT_EQ(api().inject("stale@now+0.02"), 0);
  const double q = api().true_position(0);
  const BoardReading first = read_ok();
  for (int k = 1; k < 10; ++k) {
    const BoardReading r = read_ok();
    EXPECT_EQ(r.position, first.position) << k;
    EXPECT_EQ(r.speed, first.speed) << k;
    EXPECT_EQ(r.current, first.current) << k;
  }
  EXPECT_GT(api().true_position(0) - q, 5 * kRadPerCount) << "the arm moved meanwhile";
  read_ok();
  EXPECT_NE(read_ok().position[0], first.position[0]) << "fresh again after the window";
}

TEST_F(FakeHil, OvertempReadsFiftyFiveDegrees) {
  setenv(kFaultsVariable, "overtemp:2@0.01", 1);
  open();
  for (int k = 0; k < 10; ++k) {
    const BoardReading r = read_ok();
    const bool due = k >= 5;
    EXPECT_EQ(r.temperature[2] == 55.0, due) << "read at " << 0.002 * k << " s";
    EXPECT_LT(r.temperature[1], 26.0);
  }
  ASSERT_EQ(api().inject("overtemp:0@now"), 0);
  EXPECT_EQ(read_ok().temperature[0], 55.0);
}

TEST_F(FakeHil, MalformedFaultSpecificationsAreRefusedWithTheReason) {
  open();
  for (const char* spec :
       {"bogus@1", "stale@1", "error@1", "error:x@1", "error:0@1", "overtemp:4@1", "overtemp:1@1+2", "timeout@soon",
        "timeout@-1", "unplug@1+1", "timeout@1+0", "timeout@1,", "timeout:3@1", "timeout"}) {
    EXPECT_LT(api().inject(spec), 0) << spec;
    const std::string text = message(-4);
    EXPECT_NE(text.find("fake_hil_inject"), std::string::npos) << text;
  }
  EXPECT_NE(message(-4).find("'timeout'"), std::string::npos) << message(-4);
  EXPECT_LT(api().inject("timeout@now,nonsense@1"), 0);
  BoardReading r;
  EXPECT_EQ(read(r), 0) << "all or nothing: the good item was not added";
  EXPECT_LT(api().inject(nullptr), 0);
}

}  // namespace
}  // namespace qarm::fake_hil

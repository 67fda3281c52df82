// The command channel's ownership: objects cross it owned on both sides, and whatever the loop
// hands back is never dropped, however many it holds.

#include "qarm/daemon/loop/command_channel.hpp"

#include <gtest/gtest.h>

#include "qarm/controller/joint_controller.hpp"

#include <memory>
#include <vector>

namespace qarm::daemon::loop {
namespace {

/// A law that counts how many of its kind are alive, to see each freed exactly once.
class CountedLaw final : public controller::JointController {
 public:
  CountedLaw() { ++alive; }
  ~CountedLaw() override { --alive; }
  CountedLaw(const CountedLaw&) = delete;
  CountedLaw& operator=(const CountedLaw&) = delete;
  void reset(const controller::JointState&) noexcept override {}
  controller::StepResult step(double, const controller::JointState&, const controller::ReferenceSample&,
                              controller::JointVector&) noexcept override {
    return {};
  }
  [[nodiscard]] const controller::JointVector& lumped_uncertainty_estimate() const noexcept override { return none_; }
  static inline int alive = 0;

 private:
  controller::JointVector none_;
};

TEST(CommandChannel, ACommandsObjectsBelongToWhoeverHoldsIt) {
  CommandChannel channel;
  LoopCommand sent;
  sent.trajectory = std::make_unique<Trajectory>(2);
  Trajectory* const object = sent.trajectory.get();
  ASSERT_TRUE(channel.push(sent));
  EXPECT_EQ(sent.trajectory, nullptr) << "handed over: the sender no longer owns it";
  EXPECT_EQ(channel.objects_out(), 2) << "the loop's first law and this one";
  LoopCommand received;
  ASSERT_TRUE(channel.pop(received));
  EXPECT_EQ(received.trajectory.get(), object);
  channel.retire(std::move(received.trajectory));
  EXPECT_EQ(channel.free_retired(), 1);
  EXPECT_EQ(channel.objects_out(), 1);
}

TEST(CommandChannel, TheLoopCanAlwaysHandBackEverythingItHolds) {
  CommandChannel channel;
  std::vector<std::unique_ptr<Trajectory>> held;  // the loop's side
  // Commands with objects until the channel refuses: it never lets the loop hold more than the
  // retired queue can take back.
  long accepted = 0;
  for (;;) {
    LoopCommand c;
    c.trajectory = std::make_unique<Trajectory>(1);
    if (!channel.push(c)) {
      EXPECT_NE(c.trajectory, nullptr) << "refused, the command keeps its object";
      break;
    }
    ++accepted;
    LoopCommand in;
    ASSERT_TRUE(channel.pop(in));
    held.push_back(std::move(in.trajectory));
  }
  EXPECT_EQ(accepted, static_cast<long>(CommandChannel::kObjectCapacity) - 1) << "one place is the loop's first law";
  // The loop hands back all it holds, its first law too: every place of the retired queue.
  for (auto& t : held) channel.retire(std::move(t));
  channel.retire(std::make_unique<CountedLaw>());
  EXPECT_EQ(channel.free_retired(), accepted + 1) << "every one came back; none was dropped";
  LoopCommand again;
  again.trajectory = std::make_unique<Trajectory>(1);
  EXPECT_TRUE(channel.push(again)) << "freed, there is room again";
}

TEST(CommandChannel, WhatIsLeftIsFreedOnceWhenTheChannelGoes) {
  CountedLaw::alive = 0;
  {
    CommandChannel channel;
    for (int k = 0; k < 3; ++k) {
      LoopCommand c;
      c.law = std::make_unique<CountedLaw>();
      ASSERT_TRUE(channel.push(c));
    }
    LoopCommand in;
    ASSERT_TRUE(channel.pop(in));
    channel.retire(std::move(in.law));  // one handed back, two still queued
    EXPECT_EQ(CountedLaw::alive, 3);
  }
  EXPECT_EQ(CountedLaw::alive, 0) << "the queued and the retired laws are freed, each once";
}

}  // namespace
}  // namespace qarm::daemon::loop

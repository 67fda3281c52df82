#pragma once
// What the command thread and the loop say to each other, through lock-free single-producer/
// single-consumer queues: commands one way; their answers, the loop's status and the objects
// it no longer uses the other. New laws and trajectories are built and validated off the
// loop; the loop only swaps pointers, at a cycle boundary, and hands the old ones back to be
// freed where freeing is allowed.

#include <array>
#include <atomic>
#include <cstdint>
#include <string_view>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/daemon/loop/supervisor.hpp"

namespace qarm::daemon {

using Trajectory = std::vector<controller::JointTrajectory>;

struct LoopCommand {
  enum class Kind : std::uint8_t {
    Start,         ///< ready: a new run (trajectory, or the current one if null); holding: resume
    Stop,          ///< running or holding: the controlled stop, then torque off
    Hold,          ///< running: slow to rest along the path and hold, torque on
    ParkHardware,  ///< fault: leave the hardware alone while the command thread recovers it
    ClearFault,    ///< fault: take the hardware back, read and check it; ready if it passes
    Reload,        ///< a new law with the same performance, blended in over blend_s
  };
  Kind kind = Kind::Start;
  std::uint64_t id = 0;
  Trajectory* trajectory = nullptr;            ///< Start; the loop owns it once accepted
  controller::JointController* law = nullptr;  ///< Reload; the loop owns it once accepted
  double blend_s = 0.0;                        ///< Reload
  bool recovered = true;                       ///< ClearFault: false when recovery failed
};

std::string_view to_string(LoopCommand::Kind kind) noexcept;

/// The loop's answer to one command.
struct CommandAck {
  std::uint64_t id = 0;
  LoopCommand::Kind kind = LoopCommand::Kind::Start;
  bool accepted = false;
  std::string_view reason;  ///< a static name: why not, or what happened
  int joint = -1;           ///< 0-based, -1 when not joint-specific
  double value = 0.0;
  double limit = 0.0;
  long cycle = 0;
  double t_s = 0.0;  ///< run time of the cycle that handled it
  long run = 0;      ///< runs started so far (a start's own number when it is accepted)
};

/// Percentiles of one of the loop's timing histograms [ns].
struct TimingSummary {
  std::int64_t p50 = 0, p99 = 0, p99_9 = 0, max = 0;
  std::uint64_t count = 0;
};

/// What the loop looks like, published every few cycles and at every change. Fixed size.
struct LoopStatus {
  static constexpr int kMaxJoints = 8;
  using Joints = std::array<double, kMaxJoints>;

  long cycle = 0;            ///< cycles since the loop started
  double uptime_s = 0.0;     ///< loop time since it started
  double t_s = 0.0;          ///< run time: the envelope's clock, 0 at each start
  double reference_s = 0.0;  ///< the trajectory's own time (it stops while holding)
  SupervisorState state = SupervisorState::Initialising;
  long runs = 0;  ///< runs started
  int joint_count = 0;
  Joints q{}, dq{}, q_ref{}, e{}, bound{}, envelope{}, tau{}, dhat{}, dq_bound{};
  bool has_fault = false;  ///< a fault was latched at some point (the latest is below)
  double fault_t_s = 0.0;
  int fault_joint = -1;
  std::string_view fault_reason;
  long faults = 0;
  long faults_cleared = 0;
  long overruns = 0;
  long missed_periods = 0;
  long hal_errors = 0;
  long reloads = 0;
  bool blending = false;  ///< a reload's blend is under way
  bool hardware_parked = false;
  TimingSummary wake_latency, compute, hal_io;
};

/// An object the loop has let go of: the command thread frees it.
struct Retired {
  controller::JointController* law = nullptr;
  Trajectory* trajectory = nullptr;
};

class CommandChannel {
 public:
  CommandChannel();
  ~CommandChannel();
  CommandChannel(const CommandChannel&) = delete;
  CommandChannel& operator=(const CommandChannel&) = delete;

  // Command thread -> loop.
  bool push(const LoopCommand& command) noexcept { return commands_.push(command); }
  bool pop(LoopCommand& command) noexcept { return commands_.pop(command); }

  // Loop -> command thread; the loop never waits, a full queue drops and counts.
  bool push(const CommandAck& ack) noexcept;
  bool pop(CommandAck& ack) noexcept { return acks_.pop(ack); }
  bool push(const LoopStatus& status) noexcept;
  bool pop(LoopStatus& status) noexcept { return status_.pop(status); }
  bool push(const Retired& retired) noexcept;
  bool pop(Retired& retired) noexcept { return retired_.pop(retired); }

  /// Frees what is left in the queues: call once neither side runs any more.
  void discard_pending() noexcept;

  [[nodiscard]] long dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  boost::lockfree::spsc_queue<LoopCommand, boost::lockfree::capacity<16>> commands_;
  boost::lockfree::spsc_queue<CommandAck, boost::lockfree::capacity<16>> acks_;
  boost::lockfree::spsc_queue<LoopStatus, boost::lockfree::capacity<64>> status_;
  boost::lockfree::spsc_queue<Retired, boost::lockfree::capacity<16>> retired_;
  std::atomic<long> dropped_{0};
};

}  // namespace qarm::daemon

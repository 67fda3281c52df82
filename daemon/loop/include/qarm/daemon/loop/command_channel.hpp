#pragma once
// What the command thread and the loop say to each other, through lock-free single-producer/
// single-consumer queues: commands one way; their answers, the loop's status and the objects
// it no longer uses the other. New laws and trajectories are built and validated off the
// loop and owned by a std::unique_ptr on either side; only the queues hold them as pointers.
// The loop swaps them in at a cycle boundary and hands the old ones back to be freed on the
// command thread, never on its own.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <string_view>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/loop/stream_channel.hpp"
#include "qarm/daemon/loop/supervisor_state.hpp"
#include "qarm/daemon/telemetry/reason.hpp"

namespace qarm::daemon::loop {

struct LoopCommand {
  enum class Kind : std::uint8_t {
    Start,         ///< ready: a new run (trajectory, or the current one if none); holding: resume
    Stop,          ///< running or holding: the controlled stop, then torque off
    Hold,          ///< running: slow to rest along the path and hold, torque on
    ParkHardware,  ///< fault: leave the hardware alone while the command thread recovers it
    ClearFault,    ///< fault: take the hardware back, read and check it; ready if it passes
    Reload,        ///< a new law with the same performance, blended in over blend_s
    Move,          ///< ready: a new run on `trajectory`; holding: `trajectory` from where it holds
    Recover,       ///< fault, a joint a little outside its limits: `trajectory` back inside, then stop
  };
  Kind kind = Kind::Start;
  std::uint64_t id = 0;
  std::unique_ptr<Trajectory> trajectory;            ///< Start: the new run's, none: the current one; Move
  std::unique_ptr<controller::JointController> law;  ///< Reload
  double blend_s = 0.0;                              ///< Reload
  bool recovered = true;                             ///< ClearFault, Recover: false when recovery failed
  bool stream = false;                               ///< Start: the reference comes from the stream
  /// Start: the payload the operator declares for the run [kg], put into the law's model (and the
  /// start's plan) until the next start; its static torque was checked. NaN: none declared (a new
  /// run carries none, a resume the held run's).
  double payload_kg = std::numeric_limits<double>::quiet_NaN();
};

std::string_view to_string(LoopCommand::Kind kind) noexcept;

/// The loop's answer to one command: accepted or not, and why (the result's reason).
struct CommandAck {
  std::uint64_t id = 0;
  LoopCommand::Kind kind = LoopCommand::Kind::Start;
  bool accepted = false;
  telemetry::Finding result;  ///< what happened, or why not, with the joint, value and limit of a refusal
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
  static constexpr int kMaxJoints = controller::kMaxJoints;
  using Joints = std::array<double, kMaxJoints>;

  long cycle = 0;            ///< cycles since the loop started
  double uptime_s = 0.0;     ///< loop time since it started
  double t_s = 0.0;          ///< run time: the envelope's clock, 0 at each start
  double reference_s = 0.0;  ///< the trajectory's own time (it stops while holding)
  SupervisorState state = SupervisorState::Initialising;
  long runs = 0;  ///< runs started
  int joint_count = 0;
  Joints q{}, dq{}, q_ref{}, e{}, bound{}, envelope{}, tau{}, dhat{}, dq_bound{};
  Joints heat{};            ///< each motor's modelled heat, 1 = its limit (MotorHeat)
  Joints external{};        ///< the momentum observer's external torque [N m]
  double payload_kg = 0.0;  ///< the payload declared for the run, in the law's model
  bool has_fault = false;   ///< a fault was latched at some point (the latest is below)
  double fault_t_s = 0.0;
  int fault_joint = -1;
  telemetry::Reason fault_reason = telemetry::Reason::None;
  long faults = 0;
  long faults_cleared = 0;
  long collisions = 0;
  long overruns = 0;
  long missed_periods = 0;
  long hal_errors = 0;
  long reloads = 0;
  bool blending = false;  ///< a reload's blend is under way
  bool hardware_parked = false;
  TimingSummary wake_latency, compute, hal_io;
  TimingSummary stream_latency;  ///< a setpoint's send to the cycle that took it
  stream::StreamMode stream = stream::StreamMode::Off;
};

class CommandChannel {
 public:
  static constexpr std::size_t kCommandCapacity = 16;
  /// Objects the loop may hold at once (its first law included): what it holds, what waits for
  /// it and what it has handed back together never exceed this, so handing back never fails.
  static constexpr std::size_t kObjectCapacity = 64;

  CommandChannel();
  ~CommandChannel();
  CommandChannel(const CommandChannel&) = delete;
  CommandChannel& operator=(const CommandChannel&) = delete;

  // Command thread -> loop.
  /// Hands `command` and the objects it carries to the loop. False when the queue is full, or
  /// when the loop would hold more objects than kObjectCapacity: `command` then keeps them.
  /// Command thread only.
  bool push(LoopCommand& command) noexcept;
  /// The next command, its objects now the caller's. Loop only; real-time safe.
  bool pop(LoopCommand& command) noexcept;

  // Loop -> command thread; the loop never waits, a full queue drops and counts.
  bool push(const CommandAck& ack) noexcept;
  bool pop(CommandAck& ack) noexcept { return acks_.pop(ack); }
  bool push(const LoopStatus& status) noexcept;
  bool pop(LoopStatus& status) noexcept { return status_.pop(status); }

  /// Hands back an object the loop no longer uses, to be freed on the command thread. Never
  /// drops one: the queue holds kObjectCapacity, which push() keeps the loop's objects within.
  /// Loop only; real-time safe.
  void retire(std::unique_ptr<controller::JointController> law) noexcept;
  void retire(std::unique_ptr<Trajectory> trajectory) noexcept;
  /// Frees what the loop handed back; how many objects. Command thread only.
  int free_retired() noexcept;

  /// Frees what is left in the queues: call once neither side runs any more.
  void discard_pending() noexcept;

  /// Answers and statuses the loop could not push (full queues).
  [[nodiscard]] long dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Objects with the loop or in the queues, its first law included. Command thread only.
  [[nodiscard]] long objects_out() const noexcept { return objects_out_; }

 private:
  // A command as it crosses the queue: the only place its objects are plain pointers.
  struct Queued {
    LoopCommand::Kind kind = LoopCommand::Kind::Start;
    std::uint64_t id = 0;
    Trajectory* trajectory = nullptr;
    controller::JointController* law = nullptr;
    double blend_s = 0.0;
    bool recovered = true;
    bool stream = false;
    double payload_kg = std::numeric_limits<double>::quiet_NaN();
  };
  struct Retired {
    controller::JointController* law = nullptr;
    Trajectory* trajectory = nullptr;
  };
  void hand_back(const Retired& retired) noexcept;

  boost::lockfree::spsc_queue<Queued, boost::lockfree::capacity<kCommandCapacity>> commands_;
  boost::lockfree::spsc_queue<CommandAck, boost::lockfree::capacity<16>> acks_;
  boost::lockfree::spsc_queue<LoopStatus, boost::lockfree::capacity<64>> status_;
  boost::lockfree::spsc_queue<Retired, boost::lockfree::capacity<kObjectCapacity>> retired_;
  long objects_out_ = 1;  ///< the loop's first law; then every object pushed, less those freed
  std::atomic<long> dropped_{0};
};

/// Hands `object` back through `channel` to be freed off the loop. Without a channel (no
/// command ever handed the loop an object then) it is freed here.
template <class T>
void retire_through(CommandChannel* channel, std::unique_ptr<T> object) noexcept {
  if (object && channel != nullptr) channel->retire(std::move(object));
}

}  // namespace qarm::daemon::loop

#pragma once
// The fixed-rate cycle. The loop owns timing: absolute deadlines, overrun counting and the
// graded overrun policy; every cycle reads, checks, runs the law, checks, writes and pushes
// one sample. With the torque off (ready, fault) it still reads and feeds the device every
// cycle. Commands (start, stop, hold, clear-fault, reload) arrive through a CommandChannel
// and take effect at a cycle boundary. Everything is allocated in the constructor and by the
// command thread; run() never allocates.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>

#include "qarm/config/daemon_config.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/ground_truth.hpp"
#include "qarm/daemon/loop/latency_histogram.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/hal/timed_hardware.hpp"

namespace qarm::daemon {

struct LoopTiming {
  LatencyHistogram wake_latency;  ///< actual wake minus deadline
  LatencyHistogram compute;       ///< the cycle's work without the HAL calls
  LatencyHistogram hal_io;        ///< read plus write
  long overruns = 0;              ///< cycles that ended after the next deadline
  long missed_periods = 0;        ///< deadlines skipped to get back on the grid
  int max_consecutive_overruns = 0;
  static constexpr int kRecordedOverruns = 64;
  std::array<long, kRecordedOverruns> overrun_cycles{};  ///< the first ones
};

/// A state change, kept for the run summary (the loop records at most kRecorded).
struct Transition {
  long cycle = 0;
  double t_s = 0.0;
  SupervisorState from = SupervisorState::Initialising;
  SupervisorState to = SupervisorState::Initialising;
  std::string_view cause;
};

class ControlLoop {
 public:
  static constexpr int kRecordedTransitions = 16;

  static constexpr int kStatusDecimation = 10;      ///< a LoopStatus every this many cycles
  static constexpr int kTimingRefreshCycles = 250;  ///< percentiles in LoopStatus refreshed this often

  /// Builds the law, estimator and supervisor for `config`; throws on a bad model. `hardware`,
  /// `clock`, `channel`, `truth` and `commands` (both may be null) must outlive the loop.
  ControlLoop(const config::DaemonConfig& config, hal::JointHardware& hardware, LoopClock& clock,
              TelemetryChannel& channel, GroundTruth* truth, CommandChannel* commands = nullptr);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Start-up, then cycles until the end: in loop.mode run when the run ends (stopped,
  /// duration reached, or fault); in service mode when a stop request finds the torque off.
  /// Closes the channel at the end. Call once, on the loop thread. Real-time safe.
  void run() noexcept;

  /// From any thread: request_stop asks for a controlled stop and then the end of run();
  /// request_torque_off takes the torque off at once and ends it.
  void request_stop() noexcept { stop_requested_.store(true, std::memory_order_release); }
  void request_torque_off() noexcept { torque_off_requested_.store(true, std::memory_order_release); }
  /// From any thread: whether run() has returned.
  [[nodiscard]] bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }
  /// From any thread: cycles run so far (the watchdog's measure of progress).
  [[nodiscard]] long progress() const noexcept { return progress_.load(std::memory_order_relaxed); }
  /// From any thread: the state, updated every transition.
  [[nodiscard]] SupervisorState state() const noexcept { return supervisor_state_.load(std::memory_order_acquire); }

  // After run() has returned:
  [[nodiscard]] const std::optional<FaultRecord>& fault() const noexcept { return fault_; }
  [[nodiscard]] long cycles() const noexcept { return cycles_run_; }
  [[nodiscard]] const RunStatistics& statistics() const noexcept { return statistics_; }
  [[nodiscard]] const LoopTiming& timing() const noexcept { return timing_; }
  [[nodiscard]] int transition_count() const noexcept { return transition_count_; }
  [[nodiscard]] const std::array<Transition, kRecordedTransitions>& transitions() const noexcept {
    return transitions_;
  }
  /// The torque written last [N m] (zero after the torque went off).
  [[nodiscard]] const controller::JointVector& last_torque() const noexcept { return torque_; }
  [[nodiscard]] long runs() const noexcept { return runs_; }
  [[nodiscard]] long faults_cleared() const noexcept { return faults_cleared_; }
  [[nodiscard]] long reloads() const noexcept { return reloads_; }
  /// From any thread: a law of `law` on the loop's nominal model, for a reload. Building one
  /// reads only the model's joint count, never its state. Throws std::invalid_argument.
  [[nodiscard]] std::unique_ptr<controller::JointController> make_law(const config::ControllerConfig& law);
  /// The law in use; after run() has returned, or from the loop thread.
  [[nodiscard]] const controller::JointController& law() const noexcept { return *controller_; }

 private:
  enum class CycleEnd : std::uint8_t { Continue, Finished };

  /// Where the reference's own time s stands: s(t) = s0 + the integral of a rate that moves
  /// linearly from r0 to r1 over duration_s from t0, then stays at r1.
  struct TimeScaling {
    bool active = false;  ///< false: s = t, the plain run
    double t0 = 0.0, s0 = 0.0, r0 = 1.0, r1 = 1.0, duration_s = 0.0;
  };

  bool start_up() noexcept;
  CycleEnd cycle(long index, std::int64_t deadline_ns, std::int64_t wake_ns) noexcept;
  CycleEnd idle_cycle(long index, double t_s) noexcept;
  bool handle_requests(long index, double t_s) noexcept;
  void handle_command(long index, double t_s) noexcept;
  void acknowledge(const LoopCommand& command, long index, double t_s, bool accepted, std::string_view reason,
                   int joint = -1, double value = 0.0, double limit = 0.0) noexcept;
  void start_run(const LoopCommand& command, long index, double t_s) noexcept;
  void clear_fault(const LoopCommand& command, long index, double t_s) noexcept;
  void reload(const LoopCommand& command, long index, double t_s) noexcept;
  void retire(controller::JointController* law, Trajectory* trajectory) noexcept;
  [[nodiscard]] bool torque_on() const noexcept;
  /// Whether reaching the torque-off state `to` ends run().
  [[nodiscard]] bool ends_in(SupervisorState to) const noexcept;
  double reference_time(double t_s, double& rate, double& rate_dot) const noexcept;
  void change_rate(double t_s, double to_rate, double over_s) noexcept;
  void evaluate_reference(double t_s) noexcept;
  controller::StepResult step_law(double t_s) noexcept;
  void publish_status(long index, double t_s) noexcept;
  void begin_stop(long index, double t_s, std::string_view cause) noexcept;
  /// Zero torque written and the hardware disabled; false if neither call reached it.
  bool remove_torque() noexcept;
  void torque_off(long index, double t_s, SupervisorState to, std::string_view cause) noexcept;
  void enter_fault(long index, double t_s, const Verdict& verdict) noexcept;
  void transition(long index, double t_s, SupervisorState to, std::string_view cause, int joint = -1,
                  double value = 0.0, double limit = 0.0) noexcept;
  void record_sample(long index, double t_s, std::int64_t wake_latency_ns, std::int64_t work_ns, std::int64_t io_ns,
                     bool final) noexcept;
  bool account_overrun(long index, double t_s, std::int64_t deadline_ns, std::int64_t end_ns) noexcept;

  const config::DaemonConfig& config_;
  hal::TimedHardware hardware_;
  LoopClock& clock_;
  TelemetryChannel& channel_;
  GroundTruth* truth_;
  CommandChannel* commands_;
  bool service_;
  controller::RigidBodyDynamics nominal_;
  controller::JointController* controller_ = nullptr;  ///< owned
  controller::JointController* blend_from_ = nullptr;  ///< owned; the law a reload replaces, while blending
  double blend_start_s_ = 0.0;
  double blend_duration_s_ = 0.0;
  controller::JointVector blend_torque_;
  const Trajectory* trajectory_;  ///< config.run.trajectory, or one a start handed over (owned)
  controller::VelocityEstimator estimator_;
  Supervisor supervisor_;
  RunStatistics statistics_;

  controller::JointState state_;
  controller::ReferenceSample reference_;
  controller::JointVector torque_, zero_torque_;
  TelemetryRecord record_;
  LoopTiming timing_;
  std::optional<FaultRecord> fault_;

  std::int64_t period_ns_;
  double period_s_;
  long duration_cycles_;  ///< 0: unlimited
  long cycles_run_ = 0;
  int consecutive_overruns_ = 0;
  int consecutive_hal_errors_ = 0;
  std::array<long, 1024> overrun_window_{};  ///< cycle indices of recent overruns, a ring
  int overrun_window_head_ = 0;
  int overrun_window_size_ = 0;
  double stop_start_s_ = 0.0;
  TimeScaling scaling_;
  long run_origin_ = 0;  ///< the loop cycle at which the current run's time is 0
  long runs_ = 0;
  long faults_ = 0;
  long faults_cleared_ = 0;
  long reloads_ = 0;
  long hal_errors_ = 0;
  bool hardware_parked_ = false;
  bool have_command_ = false;
  LoopCommand command_;
  LoopStatus status_;
  SupervisorState published_state_ = SupervisorState::Initialising;

  std::array<Transition, kRecordedTransitions> transitions_{};
  int transition_count_ = 0;

  std::atomic<SupervisorState> supervisor_state_{SupervisorState::Initialising};
  std::atomic<bool> stop_requested_{false};  ///< the end of run(), after a controlled stop
  std::atomic<bool> torque_off_requested_{false};
  std::atomic<bool> finished_{false};
  std::atomic<long> progress_{0};
};

}  // namespace qarm::daemon

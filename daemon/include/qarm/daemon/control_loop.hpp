#pragma once
// The fixed-rate cycle. The loop owns timing: absolute deadlines, overrun counting and the
// graded overrun policy; every cycle reads, checks, runs the law, checks, writes and pushes
// one sample. Everything is allocated in the constructor; run() never allocates.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>

#include "qarm/config/daemon_config.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/daemon/latency_histogram.hpp"
#include "qarm/daemon/loop_clock.hpp"
#include "qarm/daemon/simulated_backend.hpp"
#include "qarm/daemon/supervisor.hpp"
#include "qarm/daemon/telemetry.hpp"
#include "qarm/daemon/telemetry_channel.hpp"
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

  /// Builds the law, estimator and supervisor for `config`; throws on a bad model. `hardware`,
  /// `clock`, `channel` and `truth` (may be null) must outlive the loop.
  ControlLoop(const config::DaemonConfig& config, hal::JointHardware& hardware, LoopClock& clock,
              TelemetryChannel& channel, GroundTruth* truth);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Start-up, then cycles until the run ends: stopped, duration reached, or fault. Closes the
  /// channel at the end. Call once, on the loop thread. Real-time safe.
  void run() noexcept;

  /// From any thread: the first asks for a controlled stop, torque_off for torque off at once.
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

 private:
  enum class CycleEnd : std::uint8_t { Continue, Finished };

  bool start_up() noexcept;
  CycleEnd cycle(long index, std::int64_t deadline_ns, std::int64_t wake_ns) noexcept;
  bool handle_requests(long index, double t_s) noexcept;
  void stopping_reference(double t_s) noexcept;
  void begin_stop(long index, double t_s, std::string_view cause) noexcept;
  /// Zero torque written and the hardware disabled; false if neither call reached it.
  bool remove_torque() noexcept;
  void torque_off(long index, double t_s, SupervisorState to, std::string_view cause) noexcept;
  void enter_fault(long index, double t_s, const Verdict& verdict) noexcept;
  void transition(long index, double t_s, SupervisorState to, std::string_view cause,
                  int joint = -1, double value = 0.0, double limit = 0.0) noexcept;
  void record_sample(long index, double t_s, std::int64_t wake_latency_ns, std::int64_t work_ns,
                     std::int64_t io_ns, bool final) noexcept;
  bool account_overrun(long index, double t_s, std::int64_t deadline_ns, std::int64_t end_ns) noexcept;

  const config::DaemonConfig& config_;
  hal::TimedHardware hardware_;
  LoopClock& clock_;
  TelemetryChannel& channel_;
  GroundTruth* truth_;
  controller::RigidBodyDynamics nominal_;
  std::unique_ptr<controller::JointController> controller_;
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

  std::array<Transition, kRecordedTransitions> transitions_{};
  int transition_count_ = 0;

  std::atomic<SupervisorState> supervisor_state_{SupervisorState::Initialising};
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> torque_off_requested_{false};
  std::atomic<bool> finished_{false};
  std::atomic<long> progress_{0};
};

}  // namespace qarm::daemon

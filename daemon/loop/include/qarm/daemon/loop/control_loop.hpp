#pragma once
// The fixed-rate loop and the one cycle that qarmd, qarm-sim and qarm-sweep all run: read,
// check the reading, run the law, check the command, write, record. The CycleTimer keeps the
// deadlines and the overrun policy; the cycle is a template step that returns Ok, Fault or
// Stop. With the torque off (ready, fault) a cycle still reads and feeds the device. Commands
// (start, stop, hold, clear-fault, reload) arrive through a CommandChannel and take effect at
// a cycle boundary. Everything is allocated in the constructor and by the command thread;
// run() never allocates, locks, logs or throws.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/momentum_observer.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/cycle_timer.hpp"
#include "qarm/daemon/loop/ground_truth.hpp"
#include "qarm/daemon/loop/law_blend.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/loop/loop_reference.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/loop/motor_heat.hpp"
#include "qarm/daemon/loop/run_snapshot.hpp"
#include "qarm/daemon/loop/start_planner.hpp"
#include "qarm/daemon/loop/status_publisher.hpp"
#include "qarm/daemon/loop/stream_channel.hpp"
#include "qarm/daemon/loop/stream_reference.hpp"
#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/hal/timed_hardware.hpp"

namespace qarm::daemon::loop {

/// How the loop acts on the supervisor's findings. qarmd always enforces them; the offline
/// tools may only observe them, to run a law exactly as published (the paper's reproduction)
/// and still report where the supervisor would have stopped it.
enum class SupervisorMode : std::uint8_t { Enforce, Observe };

inline constexpr controller::EnumNames<SupervisorMode, 2> kSupervisorModeNames{
    {{SupervisorMode::Enforce, "enforce"}, {SupervisorMode::Observe, "observe"}}};
constexpr std::string_view to_string(SupervisorMode mode) noexcept {
  return controller::name_in(kSupervisorModeNames, mode);
}

/// The supervisor's findings a loop in SupervisorMode::Observe did not act on.
struct ObservedFindings {
  long count = 0;          ///< cycles with a finding
  double first_t_s = 0.0;  ///< run time of the first
  telemetry::Finding first;
};

struct LoopOptions {
  SupervisorMode supervisor = SupervisorMode::Enforce;
  /// The setpoint stream's channel (commands.stream_socket), or null for none; must outlive the loop.
  StreamChannel* stream = nullptr;
  /// Where the loop publishes what the run summary says, every ControlLoop::kSnapshotPeriodS of
  /// loop time (qarmd writes summary.json from it as the run goes), or null for nowhere; must
  /// outlive the loop.
  LatestValue<RunSnapshot>* snapshots = nullptr;
};

class ControlLoop {
 public:
  static constexpr int kRecordedTransitions = RunSnapshot::kRecordedTransitions;
  static constexpr int kStatusDecimation = StatusPublisher::kStatusDecimation;
  static constexpr double kSnapshotPeriodS = 0.25;  ///< a RunSnapshot this often, when asked for
  /// How far a move from holding may start from the held reference [rad].
  static constexpr double kMoveStartToleranceRad = 1e-6;

  /// A loop on `settings` that runs `law` on `nominal`, the model every law of its runs is built
  /// on (it keeps both). `hardware`, `clock`, `telemetry`, `truth` and `commands` (both may be
  /// null) must outlive the loop. daemon/setup's loop_parts() makes the first three.
  ControlLoop(LoopSettings settings, std::unique_ptr<controller::RigidBodyDynamics> nominal,
              std::unique_ptr<controller::JointController> law, hal::JointHardware& hardware, LoopClock& clock,
              TelemetrySink& telemetry, GroundTruth* truth, CommandChannel* commands = nullptr,
              LoopOptions options = {});
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Start-up, then cycles until the end: in loop.mode run when the run ends (stopped,
  /// duration reached, or fault); in service mode when a stop request finds the torque off.
  /// Closes the telemetry at the end. Call once, on the loop thread. Real-time safe.
  void run() noexcept;

  /// From any thread: request_stop asks for a controlled stop and then the end of run();
  /// request_torque_off takes the torque off at once and ends it.
  void request_stop() noexcept { shared_.stop_requested.store(true, std::memory_order_release); }
  void request_torque_off() noexcept { shared_.torque_off_requested.store(true, std::memory_order_release); }
  /// From any thread: whether run() has returned.
  [[nodiscard]] bool finished() const noexcept { return shared_.finished.load(std::memory_order_acquire); }
  /// From any thread: cycles run so far (the watchdog's measure of progress).
  [[nodiscard]] long progress() const noexcept { return shared_.progress.load(std::memory_order_relaxed); }
  /// From any thread: the state, updated every transition.
  [[nodiscard]] SupervisorState state() const noexcept { return shared_.state.load(std::memory_order_acquire); }

  // After run() has returned:
  [[nodiscard]] const std::optional<telemetry::FaultRecord>& fault() const noexcept { return fault_; }
  [[nodiscard]] long cycles() const noexcept { return cycles_run_; }
  [[nodiscard]] const telemetry::RunStatistics& statistics() const noexcept { return statistics_; }
  [[nodiscard]] const LoopTiming& timing() const noexcept { return timing_; }
  [[nodiscard]] int transition_count() const noexcept { return transition_count_; }
  [[nodiscard]] const std::array<Transition, kRecordedTransitions>& transitions() const noexcept {
    return transitions_;
  }
  [[nodiscard]] long runs() const noexcept { return counters_.runs; }
  [[nodiscard]] long faults_cleared() const noexcept { return counters_.faults_cleared; }
  [[nodiscard]] long reloads() const noexcept { return counters_.reloads; }
  [[nodiscard]] const ObservedFindings& observed() const noexcept { return observed_; }
  /// Why the last start was refused before any torque (the envelope could not carry its
  /// error, docs/control.md); ok() if it was not.
  [[nodiscard]] const telemetry::Finding& start_refused() const noexcept { return start_refused_; }
  /// The envelope the last accepted run started with (T_p and h_u as planned).
  [[nodiscard]] const controller::PerformanceSpec& run_performance() const noexcept { return run_performance_; }
  /// From any thread: the nominal model the loop's laws run on, to build a reload's law on
  /// (building one reads only the model's joint count, never its state).
  [[nodiscard]] controller::RigidBodyDynamics& nominal() noexcept { return *nominal_; }
  /// From any thread: the settings the loop runs on (they never change).
  [[nodiscard]] const LoopSettings& settings() const noexcept { return settings_; }
  /// The law in use; after run() has returned, or from the loop thread.
  [[nodiscard]] const controller::JointController& law() const noexcept { return *law_; }
  /// What the run summary says now, into `out`; after run() has returned, or from the loop
  /// thread. Real-time safe.
  void snapshot(RunSnapshot& out) const noexcept;

 private:
  /// What one cycle came to: go on, a fault latched in it, or the end of run().
  enum class CycleResult : std::uint8_t { Ok, Fault, Stop };

  // The cycle (control_loop.cpp).
  bool start_up() noexcept;
  CycleResult cycle(const CycleTimer::Wake& wake) noexcept;
  CycleResult active_cycle(long index, double t_s, std::int64_t wake_latency_ns) noexcept;
  CycleResult idle_cycle(long index, double t_s) noexcept;
  [[nodiscard]] bool ends_after(CycleResult result) const noexcept;
  bool judge_lateness(const CycleTimer::Wake& wake) noexcept;
  /// The supervisor's `finding` as the loop acts on it: as it is when enforced; when only
  /// observed, counted and passed.
  telemetry::Finding supervise(const telemetry::Finding& finding, long index, double t_s) noexcept;
  /// One period of the motors' heat, from the currents they report (`measured`) or the torque
  /// written: a warning is logged; at the limit a running arm slows to rest and holds; past
  /// the fault level, the finding to fault on.
  telemetry::Finding heat_cycle(long index, double t_s, bool measured) noexcept;
  /// One period of the momentum observer (the torque written last cycle, the reading just taken)
  /// and its thresholds: past one, a running arm's run is abandoned for the reflex (enforced) or
  /// the finding is counted (observed). Real-time safe.
  void watch_for_contact(long index, double t_s) noexcept;
  /// A cycle with the torque on but no reading the observer can use (a tolerated failed read, a
  /// run starting): the torque written last is held through it. Real-time safe.
  void torque_held(long index) noexcept;
  /// The torque written last cycle into the observer's history, as of cycle `index`.
  void remember_written(long index) noexcept;
  /// `reflex_.offset`, the push's direction on the joints that felt it, scaled to `length_rad`
  /// and kept inside the limits from reflex_.anchor.
  void plan_back_off(double length_rad) noexcept;
  /// The reflex's torque: gravity compensation, the spring to where the arm stood (or backs off
  /// to) and damping. A finding if the model refused the state.
  telemetry::Finding reflex_torque(double t_s) noexcept;
  /// ThermalLimit for the hottest motor if it is at its limit (no run starts or resumes then).
  [[nodiscard]] telemetry::Finding too_hot_to_start() const noexcept;
  controller::StepResult step_law(double t_s) noexcept;
  void record_sample(long index, double t_s, std::int64_t wake_latency_ns, std::int64_t work_ns, std::int64_t io_ns,
                     bool final) noexcept;
  void publish_status(long index, double t_s) noexcept;
  /// Takes what the stream sent since the last cycle: checked into the stream's reference when
  /// one follows, else counted as not streaming.
  void take_setpoints(double t_s) noexcept;
  /// The reference at run time `t_s`: the stream's, or the trajectory's; a stream gone silent
  /// while running holds.
  void evaluate_reference(long index, double t_s) noexcept;
  /// What the status publisher needs of this cycle.
  [[nodiscard]] CycleStatus cycle_status(long index, double t_s) const noexcept;

  // Requests, stops and faults (control_loop.cpp).
  bool handle_requests(long index, double t_s) noexcept;
  void begin_stop(long index, double t_s, telemetry::Reason cause) noexcept;
  /// Zero torque written and the hardware disabled; false if neither call reached it.
  bool remove_torque() noexcept;
  void torque_off(long index, double t_s, SupervisorState to, telemetry::Reason cause) noexcept;
  void enter_fault(long index, double t_s, const telemetry::Finding& finding) noexcept;
  void transition(long index, double t_s, SupervisorState to, const telemetry::Finding& cause) noexcept;
  [[nodiscard]] bool torque_on() const noexcept;
  /// Whether reaching the torque-off state `to` ends run().
  [[nodiscard]] bool ends_in(SupervisorState to) const noexcept;
  [[nodiscard]] double run_time(long index) const noexcept {
    return static_cast<double>(index - run_origin_) * settings_.period_s();
  }

  // Commands (loop_commands.cpp).
  /// Every command waiting, in order (at most the channel's capacity).
  void handle_commands(long index, double t_s) noexcept;
  void handle_command(long index, double t_s) noexcept;
  void acknowledge(long index, double t_s, bool accepted, const telemetry::Finding& result) noexcept;
  /// From ready (or, recovering, from the fault): a new run on the command's trajectory, or
  /// the last one started, with `cause` as the state change's and `result` as the answer's.
  void start_run(long index, double t_s, telemetry::Reason cause = telemetry::Reason::StartCommand,
                 telemetry::Reason result = telemetry::Reason::Started) noexcept;
  /// Move: from ready a new run; from holding the new trajectory, if it starts where the
  /// reference holds, at rest.
  void move(long index, double t_s) noexcept;
  /// Start --stream while holding: the stream follows from where the reference holds, at rest.
  void start_stream(long index, double t_s) noexcept;
  /// Whether the reference is at rest now (a move or a stream may begin from it), and if not,
  /// the finding that refuses `why` (the joint and how far it is from `start`, if given).
  [[nodiscard]] bool reference_at_rest(const controller::ReferenceSample* start,
                                       telemetry::Finding& refusal) const noexcept;
  /// Plans the envelope's start for `trajectory` from the state just read; on acceptance the
  /// law, supervisor and statistics take it, on refusal start_refused_ says why and the event
  /// is pushed. Real-time safe.
  bool plan_start(const Trajectory& trajectory, long index, double t_s) noexcept;
  void clear_fault(long index, double t_s) noexcept;
  /// The reading just taken passes the start's checks: the fault is cleared, the state ready.
  void latch_ready(long index, double t_s) noexcept;
  /// Recover: the joints outside their limits (a little) brought back at a low speed, then the
  /// controlled stop; see Supervisor::begin_recovery.
  void recover(long index, double t_s) noexcept;
  void end_recovery() noexcept;
  void reload(long index, double t_s) noexcept;

  // The loop's parts, each with one job: where the reference comes from, a reload's blend,
  // each run's envelope start, what the other threads are told.

  const LoopSettings settings_;
  LoopOptions options_;
  hal::TimedHardware hardware_;
  LoopClock& clock_;
  TelemetrySink& telemetry_;
  GroundTruth* truth_;
  CommandChannel* commands_;
  std::unique_ptr<controller::RigidBodyDynamics> nominal_;
  std::unique_ptr<controller::JointController> law_;
  LoopReference source_;  ///< where the reference comes from: a trajectory on its own time, or the stream
  LawBlend blend_;
  StartPlanner planner_;
  LatencyHistogram stream_latency_;  ///< a setpoint's send to the cycle that takes it
  controller::VelocityEstimator estimator_;
  Supervisor supervisor_;
  MotorHeat heat_;                         ///< lives as long as the loop: a service's motors stay warm from run to run
  controller::MomentumObserver observer_;  ///< the external torque, every cycle the torque is on
  long observer_cycle_ = -2;               ///< the last cycle it was updated in; a gap restarts it
  /// The torques written, newest at written_head_: a reading read_delay_cycles old answers an older one.
  std::array<controller::JointVector, 11> written_{};
  int written_head_ = 0;
  int observer_missed_ = 0;  ///< periods since the last update without a reading
  /// The reflex's hold, from the cycle that saw the collision.
  struct ReflexHold {
    controller::JointVector anchor;  ///< where the arm stood
    controller::JointVector offset;  ///< where its spring moves to from there (back_off)
    controller::JointVector gravity;
    double start_s = 0.0;
  };
  ReflexHold reflex_;
  telemetry::RunStatistics statistics_;
  LoopTiming timing_;
  CycleTimer timer_;

  /// The cycle's working set, sized before the loop starts.
  struct CycleData {
    controller::JointState state;     ///< the reading
    hal::ActuatorReadings actuators;  ///< currents and temperatures, where the device reports them
    controller::ReferenceSample reference;
    controller::ReferenceSample reference_scratch;  ///< a move's start, checked against reference
    controller::JointVector torque;                 ///< what is written
    controller::JointVector zero_torque;
    controller::JointVector checked_torque;  ///< supervisor observe: the law's torque checked on a copy
  };
  CycleData cycle_;
  TelemetryRecord record_;
  std::optional<telemetry::FaultRecord> fault_;
  ObservedFindings observed_;
  controller::PerformanceSpec run_performance_;  ///< the configured one, with the run's h_u and T_p
  telemetry::Finding start_refused_;
  long last_observed_cycle_ = -1;

  long snapshot_cycles_;  ///< a RunSnapshot is published every this many cycles (kSnapshotPeriodS)
  long duration_cycles_;  ///< 0: unlimited
  long cycles_run_ = 0;
  int consecutive_hal_errors_ = 0;
  double stop_start_s_ = 0.0;
  long run_origin_ = 0;  ///< the loop cycle at which the current run's time is 0
  LoopCounters counters_;
  bool hardware_parked_ = false;
  bool recovering_ = false;  ///< the run is a recover's: it ends with the controlled stop
  bool have_command_ = false;
  LoopCommand command_;
  StatusPublisher status_;  ///< reads the members above: declared after them

  std::array<Transition, kRecordedTransitions> transitions_{};
  int transition_count_ = 0;

  /// What other threads read of the loop or ask of it; everything else is the loop thread's.
  struct Shared {
    std::atomic<SupervisorState> state{SupervisorState::Initialising};
    std::atomic<bool> stop_requested{false};  ///< the end of run(), after a controlled stop
    std::atomic<bool> torque_off_requested{false};
    std::atomic<bool> finished{false};
    std::atomic<long> progress{0};
  };
  Shared shared_;
};

}  // namespace qarm::daemon::loop

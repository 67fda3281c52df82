#pragma once
// qarmd put together: the control loop on its real-time thread, the telemetry writer and the
// command socket on threads of their own, the run summary at the end. main() adds the command
// line, the backend and the signals; tests drive it in-process with their own hardware and
// clock. How it is assembled stays in daemon.cpp.

#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/realtime.hpp"
#include "qarm/daemon/service/command_socket.hpp"

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

/// qarmd's exit status.
enum ExitCode : int {
  kExitOk = 0,                   ///< the run ended as asked: duration reached or stopped by signal
  kExitFault = 1,                ///< the supervisor latched a fault
  kExitConfigError = 2,          ///< a configuration file broke a rule
  kExitOutputError = 3,          ///< telemetry or summary could not be written
  kExitRealtimeRefused = 4,      ///< real-time set-up failed and loop.realtime is required
  kExitHardwareUnavailable = 5,  ///< the USB device is missing or failed the handshake
  kExitStartRefused = 6,         ///< the envelope could not carry the measured start (docs/control.md)
};

struct DaemonOptions {
  std::string telemetry_directory;  ///< telemetry.csv and summary.json go here
  bool live_status = false;         ///< draw the one-line status on stdout
  std::shared_ptr<spdlog::logger> logger;
  std::size_t prefault_heap_bytes = 32u << 20;
  std::size_t prefault_stack_bytes = 512u << 10;
};

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct DaemonResult {
  int exit_code = kExitOk;
  loop::SupervisorState state = loop::SupervisorState::Initialising;
  std::optional<telemetry::FaultRecord> fault;
  long cycles = 0;
  long samples_written = 0;
  long samples_dropped = 0;
  std::string error;  ///< why exit_code is kExitOutputError or kExitRealtimeRefused
  nlohmann::json summary;
};

class Daemon {
 public:
  /// Opens the telemetry file and builds the loop; throws std::runtime_error (unwritable
  /// telemetry) or std::invalid_argument (a model the dynamics refuse). `config`,
  /// `hardware`, `clock` and `truth` (may be null) must outlive it.
  Daemon(const config::DaemonConfig& config, hal::JointHardware& hardware, loop::LoopClock& clock,
         loop::GroundTruth* truth, DaemonOptions options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Real-time set-up, the loop, telemetry and command threads (the command socket when
  /// configured). Returns when the loop has started (or was refused). Throws
  /// CommandSocketError when the command socket cannot be set up.
  void start();
  /// From any thread: a controlled stop, then the end.
  void request_stop() noexcept;
  /// From any thread (SIGHUP): reload the configured gain file, validated on the command thread.
  void request_reload() noexcept;
  /// From any thread: the torque off at once, then the end.
  void request_torque_off() noexcept;
  [[nodiscard]] bool finished() const noexcept;
  [[nodiscard]] loop::SupervisorState state() const noexcept;
  /// Waits for every thread, writes summary.json and returns what happened. Call once.
  DaemonResult join();

  [[nodiscard]] const loop::ControlLoop& loop() const noexcept;
  /// Counters of the command socket; after join().
  [[nodiscard]] CommandServerCounters command_counters() const;
  /// The setpoint stream's counters (commands.stream_socket), null without one.
  [[nodiscard]] const loop::StreamCounters* stream_counters() const noexcept;
  [[nodiscard]] const loop::RealtimeReport& realtime() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Times [ns] of a histogram as JSON [us]: p50, p90, p99, p99.9, p99.99, max, mean, count.
nlohmann::json histogram_json(const loop::LatencyHistogram& histogram);

/// Whether the running kernel is PREEMPT_RT (/sys/kernel/realtime is 1, or uname's version
/// says PREEMPT_RT); `version` gets uname's version string.
bool kernel_is_preempt_rt(std::string& version);

}  // namespace qarm::daemon::service

#pragma once
// The consumer side of the loop's queues, on a thread of its own: samples to telemetry.csv,
// events to the log, and on a terminal a one-line live status. Not real-time.

#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "qarm/daemon/loop/latency_histogram.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/telemetry/csv_writer.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

/// The file a run's samples go to: telemetry.csv, or telemetry-0001.csv ... one per run.
std::string telemetry_file_name(long run, bool file_per_run);

class TelemetryWriter {
 public:
  /// Writes `directory`/telemetry.csv, opened here; or with `file_per_run` (loop.mode
  /// service) `directory`/telemetry-0001.csv, -0002 ... for each run, opened as the run's
  /// first sample arrives. `hardware`, if given, adds its own words to a hardware fault's log
  /// line (the HIL SDK's message). Throws std::runtime_error naming what cannot be written.
  TelemetryWriter(loop::TelemetryChannel& channel, std::string directory, bool file_per_run,
                  std::shared_ptr<spdlog::logger> logger, bool live_status,
                  const hal::JointHardware* hardware = nullptr);
  ~TelemetryWriter();
  TelemetryWriter(const TelemetryWriter&) = delete;
  TelemetryWriter& operator=(const TelemetryWriter&) = delete;

  /// Drains both queues until the channel is closed and empty, then flushes and closes the
  /// file. The thread body; never throws (a write failure is kept in error()).
  void run() noexcept;
  /// `hook` is called on the writer's thread every `period_ns` while it runs (qarmd writes
  /// summary.json as the run goes there). Before run().
  void every(std::int64_t period_ns, std::function<void()> hook) {
    hook_period_ns_ = period_ns;
    hook_ = std::move(hook);
  }

  /// From the command thread, before a command that may start run `run` reaches the loop
  /// (`file_per_run` only): the run's file is created now, and taken up when its first sample
  /// arrives, so that a run whose telemetry cannot be recorded is refused before any torque.
  /// Empty when it is ready (or none is needed), else why it cannot be created. A file made
  /// ready for a run that never came is removed at the end.
  std::string prepare_run_file(long run);

  [[nodiscard]] long samples_written() const noexcept { return written_; }

  /// Empty, or why the file is incomplete.
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  bool drain() noexcept;
  bool open_run_file(long run) noexcept;
  void log_event(const loop::LoopEvent& event) noexcept;
  /// " (the device's own words)" for a hardware finding, else empty.
  [[nodiscard]] std::string hardware_detail(const telemetry::Finding& finding) const noexcept;
  void show_status(bool final) noexcept;

  loop::TelemetryChannel& channel_;
  std::string directory_;
  bool file_per_run_;
  std::unique_ptr<telemetry::CsvTelemetryWriter> csv_;
  long file_run_ = 0;
  std::mutex prepared_mutex_;  ///< the writer thread and the command thread share prepared_
  std::unique_ptr<telemetry::CsvTelemetryWriter> prepared_;
  long prepared_run_ = 0;

  std::shared_ptr<spdlog::logger> logger_;
  bool live_status_;
  const hal::JointHardware* hardware_;
  loop::TelemetryRecord record_;
  long written_ = 0;
  std::string error_;
  // For the live status line, over what arrived since it was last drawn.
  loop::LatencyHistogram wake_latency_;
  double worst_error_ratio_ = 0.0;
  double last_t_s_ = 0.0;
  loop::SupervisorState last_state_ = loop::SupervisorState::Initialising;
  std::int64_t next_status_ns_ = 0;
  std::function<void()> hook_;
  std::int64_t hook_period_ns_ = 0;
  std::int64_t next_hook_ns_ = 0;
};

}  // namespace qarm::daemon::service

#include "qarm/daemon/service/daemon.hpp"

#include <spdlog/spdlog.h>
#include <sys/utsname.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include "command_server.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/latest_value.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/daemon/telemetry/output_file.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"
#include "stream_server.hpp"
#include "telemetry_writer.hpp"

namespace qarm::daemon::service {
namespace {

// summary.json is rewritten this often from the loop's latest snapshot (published every
// ControlLoop::kSnapshotPeriodS): a kill no handler sees loses at most 0.75 s of it.
constexpr std::int64_t kProgressSummaryPeriodNs = 500'000'000;

std::string join_lines(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += (out.empty() ? "" : "; ") + l;
  return out;
}

}  // namespace

nlohmann::json histogram_json(const loop::LatencyHistogram& h) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  return {{"p50", us(h.quantile(0.50))},      {"p90", us(h.quantile(0.90))},
          {"p99", us(h.quantile(0.99))},      {"p99_9", us(h.quantile(0.999))},
          {"p99_99", us(h.quantile(0.9999))}, {"max", us(h.max())},
          {"mean", h.mean() * 1e-3},          {"count", h.count()}};
}

struct Daemon::Impl {
  Impl(const config::DaemonConfig& config, hal::JointHardware& hardware, loop::LoopClock& clock,
       loop::GroundTruth* truth, DaemonOptions options)
      : Impl(config, hardware, clock, truth, std::move(options), setup::loop_parts(config)) {}
  Impl(const config::DaemonConfig& config, hal::JointHardware& hardware, loop::LoopClock& clock,
       loop::GroundTruth* truth, DaemonOptions options, setup::LoopParts parts)
      : config_(config),
        clock_(clock),
        options_(std::move(options)),
        // The virtual clock has no deadline to miss: its telemetry waits for room, never drops.
        channel_(config.telemetry.queue_capacity, config.scenario.robot.joint_count(), !clock.is_real()),
        writer_(channel_, options_.telemetry_directory, config.loop.mode == config::DaemonMode::Service,
                options_.logger, options_.live_status, &hardware),
        stream_channel_(config.commands.stream_socket_path.empty() ? nullptr : std::make_unique<loop::StreamChannel>()),
        snapshots_(std::make_unique<loop::LatestValue<loop::RunSnapshot>>()),
        loop_(std::move(parts.settings), std::move(parts.nominal), std::move(parts.law), hardware, clock, channel_,
              truth, &commands_,
              loop::LoopOptions{loop::SupervisorMode::Enforce, stream_channel_.get(), snapshots_.get()}),
        server_(config, loop_, commands_, channel_, hardware, options_.logger, stream_channel_.get(),
                [this](long run) { return writer_.prepare_run_file(run); }) {
    if (stream_channel_) stream_server_ = std::make_unique<StreamServer>(config, *stream_channel_, options_.logger);
    writer_.every(kProgressSummaryPeriodNs, [this] { write_progress_summary(); });
  }
  ~Impl();
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void start();
  DaemonResult join();
  void log_realtime_report() const;
  /// summary.json's text from `snapshot`; `final` once the loop has ended.
  nlohmann::json summary(const loop::RunSnapshot& snapshot, double wall_seconds, bool final) const;
  /// On the writer's thread, every kProgressSummaryPeriodNs: summary.json from the loop's latest
  /// snapshot, so a kill no handler sees loses at most the last 0.75 s of it.
  void write_progress_summary() noexcept;
  /// A summary.json still in progress was left by a qarmd that ended without writing its last
  /// (SIGKILL, signal 32, a power cut): it is kept as summary.unfinished.json, and said.
  void keep_an_unfinished_summary() const;
  [[nodiscard]] std::string summary_path() const {
    return (std::filesystem::path(options_.telemetry_directory) / "summary.json").string();
  }

  const config::DaemonConfig& config_;
  loop::LoopClock& clock_;
  DaemonOptions options_;
  loop::TelemetryChannel channel_;
  TelemetryWriter writer_;
  loop::CommandChannel commands_;
  std::unique_ptr<loop::StreamChannel> stream_channel_;              ///< with commands.stream_socket
  std::unique_ptr<loop::LatestValue<loop::RunSnapshot>> snapshots_;  ///< the loop's, to the writer's thread
  loop::ControlLoop loop_;
  CommandServer server_;
  std::unique_ptr<StreamServer> stream_server_;
  loop::RealtimeReport realtime_;
  std::string kernel_;  ///< uname's version
  bool kernel_preempt_rt_ = false;
  std::atomic<bool> started_{false};  ///< realtime_ and the kernel are known: progress may be written
  bool progress_error_logged_ = false;
  bool refused_ = false;
  std::thread loop_thread_;
  std::thread writer_thread_;
  std::int64_t start_ns_ = 0;
};

Daemon::Daemon(const config::DaemonConfig& config, hal::JointHardware& hardware, loop::LoopClock& clock,
               loop::GroundTruth* truth, DaemonOptions options)
    : impl_(std::make_unique<Impl>(config, hardware, clock, truth, std::move(options))) {}

Daemon::~Daemon() = default;

void Daemon::start() { impl_->start(); }
void Daemon::request_stop() noexcept { impl_->loop_.request_stop(); }
void Daemon::request_reload() noexcept { impl_->server_.request_reload(); }
void Daemon::request_torque_off() noexcept { impl_->loop_.request_torque_off(); }
bool Daemon::finished() const noexcept { return impl_->refused_ || impl_->loop_.finished(); }
loop::SupervisorState Daemon::state() const noexcept { return impl_->loop_.state(); }
DaemonResult Daemon::join() { return impl_->join(); }
const loop::ControlLoop& Daemon::loop() const noexcept { return impl_->loop_; }
CommandServerCounters Daemon::command_counters() const { return impl_->server_.counters(); }
const loop::StreamCounters* Daemon::stream_counters() const noexcept {
  return impl_->stream_channel_ ? &impl_->stream_channel_->counters : nullptr;
}
const loop::RealtimeReport& Daemon::realtime() const noexcept { return impl_->realtime_; }

Daemon::Impl::~Impl() {
  server_.stop();
  if (stream_server_) stream_server_->stop();
  if (loop_thread_.joinable()) {
    loop_.request_torque_off();
    loop_thread_.join();
  }
  if (writer_thread_.joinable()) {
    channel_.close();
    writer_thread_.join();
  }
}

void Daemon::Impl::start() {
  start_ns_ = loop::monotonic_now_ns();
  keep_an_unfinished_summary();
  const bool real = clock_.is_real();
  if (real) loop::lock_and_prefault_memory(options_.prefault_heap_bytes, realtime_);
  writer_thread_ = std::thread([this] { writer_.run(); });

  std::promise<void> set_up;
  std::future<void> set_up_done = set_up.get_future();
  loop_thread_ = std::thread([this, real, &set_up] {
    if (real) {
      loop::make_this_thread_realtime(config_.loop.priority, config_.loop.cpu, options_.prefault_stack_bytes,
                                      realtime_);
      refused_ =
          !realtime_.complete(config_.loop.cpu >= 0) && config_.loop.realtime == config::RealtimePolicy::Required;
    }
    set_up.set_value();
    if (refused_) {
      channel_.close();
      return;
    }
    loop_.run();
  });
  set_up_done.wait();
  kernel_preempt_rt_ = kernel_is_preempt_rt(kernel_);
  started_.store(true, std::memory_order_release);
  log_realtime_report();
  if (!refused_) server_.start();
  if (!refused_ && stream_server_) stream_server_->start();
}

void Daemon::Impl::log_realtime_report() const {
  auto& log = *options_.logger;
  if (!clock_.is_real()) {
    log.info("virtual clock: no real-time set-up; the run takes as long as it computes");
    return;
  }
  const std::string got =
      fmt::format("SCHED_FIFO {}, priority {}, CPU {}, memory {}", realtime_.sched_fifo ? "on" : "off",
                  config_.loop.priority, config_.loop.cpu >= 0 ? std::to_string(config_.loop.cpu) : "any",
                  realtime_.memory_locked ? "locked" : "not locked");
  if (realtime_.complete(config_.loop.cpu >= 0)) {
    log.info("real-time: {}", got);
  } else if (refused_) {
    log.error("real-time set-up failed and loop.realtime is required: refusing to start ({}): {}", got,
              join_lines(realtime_.problems));
  } else {
    log.warn(
        "real-time set-up incomplete, running best-effort as loop.realtime: best_effort allows "
        "({}): {}",
        got, join_lines(realtime_.problems));
  }
}

DaemonResult Daemon::Impl::join() {
  if (loop_thread_.joinable()) loop_thread_.join();
  server_.stop();
  if (stream_server_) stream_server_->stop();
  commands_.discard_pending();
  if (writer_thread_.joinable()) writer_thread_.join();
  const double wall = static_cast<double>(loop::monotonic_now_ns() - start_ns_) * 1e-9;

  DaemonResult result;
  result.state = loop_.state();
  result.fault = loop_.fault();
  result.cycles = loop_.cycles();
  result.samples_written = writer_.samples_written();
  result.samples_dropped = channel_.dropped();
  const auto last = std::make_unique<loop::RunSnapshot>();
  loop_.snapshot(*last);
  result.summary = summary(*last, wall, true);
  if (refused_) {
    result.exit_code = kExitRealtimeRefused;
    result.error = "real-time set-up refused: " + join_lines(realtime_.problems);
  } else {
    // A fault cleared with qarmctl clear-fault (loop.mode service) is history, not the outcome.
    result.exit_code = loop_.state() == loop::SupervisorState::Fault ? kExitFault : kExitOk;
    if (config_.loop.mode == config::DaemonMode::Run && !loop_.start_refused().ok()) {
      result.exit_code = kExitStartRefused;
      result.error = "start refused before any torque: " + telemetry::describe(loop_.start_refused());
    }
  }
  std::string summary_error;
  try {
    telemetry::replace_output_file(summary_path(), result.summary.dump(2) + "\n");
  } catch (const std::exception& e) {
    summary_error = e.what();
  }
  if (!writer_.error().empty() || !summary_error.empty()) {
    // A latched fault or a refused start stays the exit status; the output error is added.
    if (result.exit_code == kExitOk) result.exit_code = kExitOutputError;
    const std::string output_error = !writer_.error().empty() ? writer_.error() : summary_error;
    result.error = result.error.empty() ? output_error : result.error + "; " + output_error;
  }
  return result;
}

void Daemon::Impl::keep_an_unfinished_summary() const {
  const std::filesystem::path path = summary_path();
  std::error_code error;
  if (!std::filesystem::is_regular_file(std::filesystem::symlink_status(path, error))) return;
  std::ifstream in(path);
  const nlohmann::json last = nlohmann::json::parse(in, nullptr, false);
  if (last.is_discarded() || !last.is_object() || !last.value("in_progress", false)) return;
  const std::filesystem::path kept = path.parent_path() / "summary.unfinished.json";
  std::filesystem::rename(path, kept, error);
  if (error) return;
  options_.logger->warn(
      "the last qarmd here ended without its final summary (killed, or the power went) after {} "
      "cycles in state {}: its summary as it went is kept in {}",
      last.value("cycles", 0L), last.value("state", std::string("?")), kept.string());
}

void Daemon::Impl::write_progress_summary() noexcept {
  if (!started_.load(std::memory_order_acquire) || !snapshots_->take()) return;
  try {
    const double wall = static_cast<double>(loop::monotonic_now_ns() - start_ns_) * 1e-9;
    telemetry::replace_output_file(summary_path(), summary(snapshots_->front(), wall, false).dump(2) + "\n");
  } catch (const std::exception& e) {
    // Said once; the final summary, written at the end, reports its own failure.
    if (!progress_error_logged_) options_.logger->error("summary.json as the run goes: {}", e.what());
    progress_error_logged_ = true;
  }
}

nlohmann::json Daemon::Impl::summary(const loop::RunSnapshot& snap, double wall_seconds, bool final) const {
  const long cycles = snap.cycles;
  const std::vector<telemetry::JointStatistics> joints(snap.joints.begin(), snap.joints.begin() + snap.joint_count);
  nlohmann::json out = telemetry::summary_json(joints, snap.fault, cycles, channel_.pushed(),
                                               static_cast<double>(cycles) * config_.scenario.period_s(), wall_seconds);
  // Written as the run goes, summary.json says so; the final one (the loop has ended) does not.
  if (!final) out["in_progress"] = true;
  out["state"] = to_string(snap.state);
  // In loop.mode service a fault can be cleared: `fault` is then the latest one, no longer latched.
  out["fault_latched"] = snap.state == loop::SupervisorState::Fault;
  out["mode"] = config::to_string(config_.loop.mode);
  out["runs"] = snap.runs;
  out["faults_cleared"] = snap.faults_cleared;
  out["reloads"] = snap.reloads;
  controller::PerformanceSpec run = config_.scenario.controller.ppc.performance;
  run.preset_time_s = snap.preset_time_s;
  for (std::size_t i = 0; i < run.joints.size() && i < snap.h_u.size(); ++i) run.joints[i].h_u = snap.h_u[i];
  out["envelope_start"] = telemetry::envelope_start_json(run, snap.start_refused);
  const loop::LoopTiming& t = snap.timing;
  out["timing_us"] = {{"wake_latency", histogram_json(t.wake_latency)},
                      {"compute", histogram_json(t.compute)},
                      {"hal_io", histogram_json(t.hal_io)}};
  nlohmann::json overrun_cycles = nlohmann::json::array();
  for (long i = 0; i < std::min<long>(t.overruns, loop::LoopTiming::kRecordedOverruns); ++i) {
    overrun_cycles.push_back(t.overrun_cycles[static_cast<std::size_t>(i)]);
  }
  out["overruns"] = {{"count", t.overruns},
                     {"missed_periods", t.missed_periods},
                     {"max_consecutive", t.max_consecutive_overruns},
                     {"first_cycles", overrun_cycles},
                     {"action", config::to_string(config_.loop.overruns.action)},
                     {"stalls_absorbed", t.stalls_absorbed},
                     {"absorbed_ms", static_cast<double>(t.absorbed_ns) * 1e-6}};
  out["telemetry"] = {{"samples_pushed", channel_.pushed()},
                      {"samples_written", writer_.samples_written()},
                      {"samples_dropped", channel_.dropped()},
                      {"events_dropped", channel_.events_dropped()}};
  nlohmann::json transitions = nlohmann::json::array();
  for (int i = 0; i < std::min(snap.transition_count, loop::RunSnapshot::kRecordedTransitions); ++i) {
    const loop::Transition& tr = snap.transitions[static_cast<std::size_t>(i)];
    transitions.push_back({{"cycle", tr.cycle},
                           {"time", tr.t_s},
                           {"from", to_string(tr.from)},
                           {"to", to_string(tr.to)},
                           {"cause", to_string(tr.cause)}});
  }
  out["transitions"] = transitions;
  out["realtime"] = {{"clock", clock_.is_real() ? "real" : "virtual"},
                     {"rate_hz", config_.scenario.rate_hz()},
                     {"sched_fifo", realtime_.sched_fifo},
                     {"priority", config_.loop.priority},
                     {"cpu", config_.loop.cpu},
                     {"pinned", realtime_.pinned},
                     {"memory_locked", realtime_.memory_locked},
                     {"policy", config::to_string(config_.loop.realtime)},
                     {"problems", realtime_.problems},
                     {"kernel_preempt_rt", kernel_preempt_rt_},
                     {"kernel", kernel_}};
  return out;
}

bool kernel_is_preempt_rt(std::string& version) {
  utsname name{};
  version = ::uname(&name) == 0 ? std::string(name.version) : std::string();
  std::ifstream flag("/sys/kernel/realtime");
  int value = 0;
  if (flag >> value && value == 1) return true;
  return version.find("PREEMPT_RT") != std::string::npos;
}

}  // namespace qarm::daemon::service

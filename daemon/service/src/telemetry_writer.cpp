#include "telemetry_writer.hpp"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "qarm/daemon/loop/loop_clock.hpp"

namespace qarm::daemon::service {
namespace {

constexpr std::int64_t kStatusPeriodNs = 250'000'000;

}  // namespace

std::string telemetry_file_name(long run, bool file_per_run) {
  return file_per_run ? fmt::format("telemetry-{:04d}.csv", run) : std::string("telemetry.csv");
}

TelemetryWriter::TelemetryWriter(loop::TelemetryChannel& channel, std::string directory, bool file_per_run,
                                 std::shared_ptr<spdlog::logger> logger, bool live_status,
                                 const hal::JointHardware* hardware)
    : channel_(channel),
      directory_(std::move(directory)),
      file_per_run_(file_per_run),
      logger_(std::move(logger)),
      live_status_(live_status),
      hardware_(hardware) {
  record_.sample.resize(channel.joint_count());
  std::filesystem::create_directories(directory_);
  if (!file_per_run_) {
    csv_ = std::make_unique<telemetry::CsvTelemetryWriter>(
        (std::filesystem::path(directory_) / telemetry_file_name(1, false)).string(), channel.joint_count());
  } else if (::access(directory_.c_str(), W_OK) != 0) {
    throw std::runtime_error("cannot write telemetry into " + directory_ + ": " + std::strerror(errno));
  }
}

std::string TelemetryWriter::prepare_run_file(long run) {
  if (!file_per_run_) return {};
  const std::lock_guard lock(prepared_mutex_);
  if (prepared_ && prepared_run_ == run) return {};
  try {
    const auto path = std::filesystem::path(directory_) / telemetry_file_name(run, true);
    prepared_ = std::make_unique<telemetry::CsvTelemetryWriter>(path.string(), channel_.joint_count());
    prepared_run_ = run;
    return {};
  } catch (const std::exception& e) {
    prepared_.reset();
    return e.what();
  }
}

bool TelemetryWriter::open_run_file(long run) noexcept {
  try {
    if (csv_) csv_->close();
    csv_.reset();
    file_run_ = run;
    const auto path = std::filesystem::path(directory_) / telemetry_file_name(run, true);
    {
      const std::lock_guard lock(prepared_mutex_);
      if (prepared_ && prepared_run_ == run) csv_ = std::move(prepared_);
    }
    if (!csv_) csv_ = std::make_unique<telemetry::CsvTelemetryWriter>(path.string(), channel_.joint_count());
    logger_->info("run {}: telemetry in {}", run, path.string());
    return true;
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = e.what();
    logger_->error("run {}: no telemetry: {}", run, e.what());
    return false;
  }
}

TelemetryWriter::~TelemetryWriter() = default;

void TelemetryWriter::run() noexcept {
  for (;;) {
    // Read the flag first: whatever was pushed before close() is then seen by drain().
    const bool closed = channel_.closed();
    const bool busy = drain();
    if (live_status_ && loop::monotonic_now_ns() >= next_status_ns_) show_status(false);
    if (hook_ && loop::monotonic_now_ns() >= next_hook_ns_) {
      hook_();
      next_hook_ns_ = loop::monotonic_now_ns() + hook_period_ns_;
    }
    if (closed && !busy) break;
    if (!busy) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (live_status_) show_status(true);
  try {
    if (csv_) csv_->close();
  } catch (const std::exception& e) {
    error_ = e.what();
  }
  const std::lock_guard lock(prepared_mutex_);
  if (prepared_) {
    // Made ready for a run that never started: nothing but its header.
    prepared_.reset();
    std::error_code ignored;
    std::filesystem::remove(std::filesystem::path(directory_) / telemetry_file_name(prepared_run_, true), ignored);
  }
}

bool TelemetryWriter::drain() noexcept {
  bool any = false;
  loop::LoopEvent event;
  while (channel_.pop(event)) {
    any = true;
    log_event(event);
  }
  for (int i = 0; i < 256 && channel_.pop(record_); ++i) {
    any = true;
    if (file_per_run_ && record_.run != file_run_) open_run_file(record_.run);
    if (!csv_) continue;  // the run's file could not be opened: error() says why
    csv_->write(record_.sample);
    ++written_;
    wake_latency_.add(record_.wake_latency_ns);
    for (Eigen::Index j = 0; j < record_.sample.e.size(); ++j) {
      const double ratio = std::abs(record_.sample.e[j]) / record_.sample.bound[j];
      if (std::isfinite(ratio)) worst_error_ratio_ = std::max(worst_error_ratio_, ratio);
    }
    last_t_s_ = record_.sample.t_s;
    last_state_ = record_.state;
  }
  return any;
}

namespace {

bool is_hardware_reason(telemetry::Reason r) {
  return r == telemetry::Reason::HalTimeout || r == telemetry::Reason::HalDisconnected ||
         r == telemetry::Reason::HalDeviceFault || r == telemetry::Reason::HalBadFrame;
}

}  // namespace

std::string TelemetryWriter::hardware_detail(const telemetry::Finding& f) const noexcept {
  if (hardware_ == nullptr || !is_hardware_reason(f.reason)) return {};
  try {
    const std::string said = hardware_->describe_last_error();
    return said.empty() ? std::string() : " (" + said + ")";
  } catch (...) {
    return {};
  }
}

void TelemetryWriter::log_event(const loop::LoopEvent& e) noexcept {
  if (live_status_) std::fputs("\r\033[K", stdout);  // the log line replaces the status line
  switch (e.kind) {
    case loop::LoopEvent::Kind::Transition: {
      const telemetry::Finding& f = e.finding;
      const auto level = e.to == loop::SupervisorState::Fault ? spdlog::level::err : spdlog::level::info;
      if (f.joint >= 0) {
        logger_->log(level, "state {} -> {} at t = {:.3f} s (cycle {}): {}, joint {}: {:.6g} against {:.6g}",
                     to_string(e.from), to_string(e.to), e.t_s, e.cycle, to_string(f.reason), f.joint + 1, f.value,
                     f.limit);
      } else {
        logger_->log(level, "state {} -> {} at t = {:.3f} s (cycle {}): {}{}", to_string(e.from), to_string(e.to),
                     e.t_s, e.cycle, to_string(f.reason), hardware_detail(f));
      }
      break;
    }
    case loop::LoopEvent::Kind::Overrun:
      logger_->warn(
          "overrun at t = {:.3f} s (cycle {}): the cycle ended {:.3f} ms after its deadline "
          "(period {:.3f} ms)",
          e.t_s, e.cycle, e.finding.value * 1e3, e.finding.limit * 1e3);
      break;
    case loop::LoopEvent::Kind::HalError:
      logger_->warn("hardware read failed at t = {:.3f} s (cycle {}): {}{}", e.t_s, e.cycle,
                    to_string(e.finding.reason), hardware_detail(e.finding));
      break;
    case loop::LoopEvent::Kind::Observed:
      logger_->warn("supervisor, observing only, let pass at t = {:.3f} s (cycle {}): {}", e.t_s, e.cycle,
                    telemetry::describe(e.finding));
      break;
    case loop::LoopEvent::Kind::Notice:
      logger_->warn("at t = {:.3f} s (cycle {}): {}: {}", e.t_s, e.cycle, to_string(e.finding.reason),
                    telemetry::describe(e.finding));
      break;
    case loop::LoopEvent::Kind::StartRefused:
      logger_->error("start refused before any torque (cycle {}): {}: {}", e.cycle, to_string(e.finding.reason),
                     telemetry::describe(e.finding));
      break;
  }
  // Give the asynchronous logger time to print before the status line is drawn again.
  next_status_ns_ = loop::monotonic_now_ns() + kStatusPeriodNs / 2;
}

void TelemetryWriter::show_status(bool final) noexcept {
  std::fprintf(stdout, "\r\033[Kt %8.3f s  %-8.*s  worst |e|/bound %.3f  wake p99 %.1f us  samples %ld  dropped %ld",
               last_t_s_, static_cast<int>(to_string(last_state_).size()), to_string(last_state_).data(),
               worst_error_ratio_, static_cast<double>(wake_latency_.quantile(0.99)) * 1e-3, written_,
               channel_.dropped());
  if (final) std::fputc('\n', stdout);
  std::fflush(stdout);
  worst_error_ratio_ = 0.0;
  next_status_ns_ = loop::monotonic_now_ns() + kStatusPeriodNs;
}

}  // namespace qarm::daemon::service

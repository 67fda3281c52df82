#include "qarm/daemon/telemetry_writer.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "qarm/daemon/loop_clock.hpp"

namespace qarm::daemon {
namespace {

constexpr std::int64_t kStatusPeriodNs = 250'000'000;

}  // namespace

TelemetryWriter::TelemetryWriter(TelemetryChannel& channel, const std::string& csv_path,
                                 std::shared_ptr<spdlog::logger> logger, bool live_status)
    : channel_(channel),
      csv_(csv_path, channel.joint_count()),
      logger_(std::move(logger)),
      live_status_(live_status) {
  record_.sample.resize(channel.joint_count());
}

TelemetryWriter::~TelemetryWriter() = default;

void TelemetryWriter::run() noexcept {
  for (;;) {
    // Read the flag first: whatever was pushed before close() is then seen by drain().
    const bool closed = channel_.closed();
    const bool busy = drain();
    if (live_status_ && monotonic_now_ns() >= next_status_ns_) show_status(false);
    if (closed && !busy) break;
    if (!busy) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (live_status_) show_status(true);
  try {
    csv_.close();
  } catch (const std::exception& e) {
    error_ = e.what();
  }
}

bool TelemetryWriter::drain() noexcept {
  bool any = false;
  LoopEvent event;
  while (channel_.pop(event)) {
    any = true;
    log_event(event);
  }
  for (int i = 0; i < 256 && channel_.pop(record_); ++i) {
    any = true;
    csv_.write(record_.sample);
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

void TelemetryWriter::log_event(const LoopEvent& e) noexcept {
  if (live_status_) std::fputs("\r\033[K", stdout);  // the log line replaces the status line
  switch (e.kind) {
    case LoopEvent::Kind::Transition: {
      const auto level = e.to == SupervisorState::Fault ? spdlog::level::err : spdlog::level::info;
      if (e.joint >= 0) {
        logger_->log(level, "state {} -> {} at t = {:.3f} s (cycle {}): {}, joint {}: {:.6g} against {:.6g}",
                     to_string(e.from), to_string(e.to), e.t_s, e.cycle, e.cause, e.joint + 1,
                     e.value, e.limit);
      } else {
        logger_->log(level, "state {} -> {} at t = {:.3f} s (cycle {}): {}", to_string(e.from),
                     to_string(e.to), e.t_s, e.cycle, e.cause);
      }
      break;
    }
    case LoopEvent::Kind::Overrun:
      logger_->warn("overrun at t = {:.3f} s (cycle {}): the cycle ended {:.3f} ms after its deadline "
                    "(period {:.3f} ms)",
                    e.t_s, e.cycle, e.value * 1e3, e.limit * 1e3);
      break;
    case LoopEvent::Kind::HalError:
      logger_->warn("hardware read failed at t = {:.3f} s (cycle {}): {}", e.t_s, e.cycle, e.cause);
      break;
  }
  // Give the asynchronous logger time to print before the status line is drawn again.
  next_status_ns_ = monotonic_now_ns() + kStatusPeriodNs / 2;
}

void TelemetryWriter::show_status(bool final) noexcept {
  std::fprintf(stdout, "\r\033[Kt %8.3f s  %-8.*s  worst |e|/bound %.3f  wake p99 %.1f us  samples %ld  dropped %ld",
               last_t_s_, static_cast<int>(to_string(last_state_).size()), to_string(last_state_).data(),
               worst_error_ratio_, static_cast<double>(wake_latency_.quantile(0.99)) * 1e-3, written_,
               channel_.dropped());
  if (final) std::fputc('\n', stdout);
  std::fflush(stdout);
  worst_error_ratio_ = 0.0;
  next_status_ns_ = monotonic_now_ns() + kStatusPeriodNs;
}

}  // namespace qarm::daemon

#pragma once
// The requests that need the loop (start, stop, hold, clear-fault, reload, move-to, home; from
// a client or SIGHUP), one at a time: each is prepared off the loop (a trajectory or gain file
// loaded and validated, a move planned, a law built), handed over, and answered once the loop has answered, or when it
// has not within 2 s. A clear-fault is two steps: the loop parks the hardware, this thread
// recovers it, then the loop takes it back. Not real-time: the command thread.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>

#include "qarm/config/client_file.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "status_report.hpp"

namespace spdlog {
class logger;
}
namespace qarm::hal {
class JointHardware;
}

namespace qarm::daemon {

class ControlLoop;

class CommandJobs {
 public:
  /// Hands a reply line to client `client` (never called for SIGHUP's client 0).
  using Reply = std::function<void(std::uint64_t client, const std::string& line)>;

  /// The loop's latest status, or null before the first.
  using LatestStatus = std::function<const LoopStatus*()>;

  /// `hardware` is what clear-fault recovers; all must outlive the jobs. A move starts from
  /// what `status` says.
  CommandJobs(const config::DaemonConfig& config, ControlLoop& loop, CommandChannel& channel,
              hal::JointHardware& hardware, spdlog::logger& log, Reply reply, LatestStatus status);
  ~CommandJobs();
  CommandJobs(const CommandJobs&) = delete;
  CommandJobs& operator=(const CommandJobs&) = delete;

  /// `request` from `client` (0: SIGHUP, whose answer goes to the log only), queued.
  void add(std::uint64_t client, const Request& request);
  /// The loop's answer to the command in flight.
  void answer(const CommandAck& ack);
  /// A loop that ended or did not answer in time gets its job answered for it; the next job
  /// is handed over. Call on every turn of the command thread.
  void turn(std::int64_t now_ns);
  /// Every job still waiting is answered "qarmd is shutting down".
  void abandon();

  /// The gain file of the last reload and the trajectory of the last start.
  [[nodiscard]] const RunFiles& files() const noexcept { return files_; }

 private:
  struct Job;
  void start_next();
  void reply(const Job& job, const std::string& line);
  [[nodiscard]] config::ClientFile read_client_file(const std::string& path) const;
  /// A move-to or home: the move from where the arm holds (or, torque off, stands) to the goal,
  /// in the shortest time the limits allow or the one asked for. Throws std::runtime_error.
  [[nodiscard]] std::unique_ptr<Trajectory> plan_move(Job& job) const;
  /// A start --stream: the reference holds where the arm stands (or holds) until the first
  /// setpoint. Throws std::runtime_error.
  [[nodiscard]] std::unique_ptr<Trajectory> plan_stream_start(Job& job) const;

  const config::DaemonConfig& config_;
  ControlLoop& loop_;
  CommandChannel& channel_;
  hal::JointHardware& hardware_;
  spdlog::logger& log_;
  Reply reply_;
  LatestStatus status_;
  std::deque<std::unique_ptr<Job>> queued_;
  std::unique_ptr<Job> in_flight_;
  std::uint64_t next_command_id_ = 1;
  RunFiles files_;
};

}  // namespace qarm::daemon

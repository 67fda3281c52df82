#pragma once
// The requests that need the loop (start, stop, hold, clear-fault, recover, reload, move-to,
// home; from a client or SIGHUP). Each is prepared off the loop (a trajectory or gain file
// loaded and validated, a move planned, a law built), handed over, and answered once the loop
// has answered, or when it has not within 2 s. A file is loaded on the FileLoader's thread, so
// the command thread goes on reading its sockets meanwhile. Jobs are handed over one at a time,
// in order, except a stop and a hold: each goes to the loop as soon as it is read, whatever
// waits or loads, and ends every start, move and home that was waiting for its turn (they are
// answered "superseded"). A clear-fault or recover is two steps: the loop parks the hardware,
// this thread recovers it, then the loop takes it back. Not real-time: the command thread.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "file_loader.hpp"
#include "qarm/config/client_file.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "status_report.hpp"

namespace spdlog {
class logger;
}
namespace qarm::hal {
class JointHardware;
}

namespace qarm::daemon::service {

class CommandJobs {
 public:
  /// Hands a reply line to client `client` (never called for SIGHUP's client 0).
  using Reply = std::function<void(std::uint64_t client, const std::string& line)>;

  /// The loop's latest status, or null before the first.
  using LatestStatus = std::function<const loop::LoopStatus*()>;

  /// Makes ready the telemetry file of run `run` before a command that may start it reaches the
  /// loop; empty when it is ready (or none is needed), else why it cannot be created.
  using PrepareRunFile = std::function<std::string(long run)>;

  /// `hardware` is what clear-fault recovers; all must outlive the jobs. A move starts from
  /// what `status` says. `wake_fd` (an eventfd the command thread polls) is written when a file
  /// has loaded.
  CommandJobs(const config::DaemonConfig& config, loop::ControlLoop& loop, loop::CommandChannel& channel,
              hal::JointHardware& hardware, spdlog::logger& log, Reply reply, LatestStatus status,
              PrepareRunFile prepare_run_file = {});
  ~CommandJobs();
  CommandJobs(const CommandJobs&) = delete;
  CommandJobs& operator=(const CommandJobs&) = delete;

  /// The eventfd the loader writes when a file has loaded (the command thread's).
  void set_wake_fd(int wake_fd) noexcept { loader_.set_wake_fd(wake_fd); }

  /// `request` from `client` (0: SIGHUP, whose answer goes to the log only): a stop or a hold
  /// goes to the loop now; anything else waits its turn.
  void add(std::uint64_t client, const protocol::Request& request);
  /// The loop's answer to a command in flight.
  void answer(const loop::CommandAck& ack);
  /// A loop that ended or did not answer in time gets its job answered for it; a file that has
  /// loaded is handed over; the next job is started. Call on every turn of the command thread.
  void turn(std::int64_t now_ns);
  /// Every job still waiting, loading or in flight is answered "qarmd is shutting down"; a load
  /// under way is asked to give up.
  void abandon();

  /// The gain file of the last reload and the trajectory of the last start.
  [[nodiscard]] const RunFiles& files() const noexcept { return files_; }

 private:
  struct Job;
  void start_next();
  /// Prepares what `job` hands to the loop (its command's trajectory or law); a refusal goes
  /// into job.refusal. Runs on the loader's thread for a job that reads a file (`stop` is then
  /// its cancellation), on the command thread for the others.
  void prepare(Job& job, const std::stop_token& stop) const;
  void prepare_file(Job& job, const std::stop_token& stop) const;
  /// A start's payload: the request's, else its trajectory file's, else none; refused above the
  /// robot's rating or where its static torque exceeds a continuous rating along the trajectory.
  void declare_payload(Job& job, const std::stop_token& stop) const;
  /// Pushes `job`'s command to the loop; it is then in flight, or refused.
  void hand_over(std::unique_ptr<Job> job);
  /// Gives `job`'s command its id and pushes it, with the deadline for the loop's answer; false,
  /// the client told why, when the loop has ended or its queue is full.
  bool push_to_loop(Job& job);
  /// A stop or hold from `job`, to the loop at once; every start, move and home waiting for its
  /// turn or loading is superseded by it.
  void hand_over_urgent(std::unique_ptr<Job> job);
  void supersede_motion(protocol::Request::Kind by);
  void reply(const Job& job, const std::string& line);
  void refuse(const Job& job, const std::string& why);
  [[nodiscard]] config::ClientFile read_client_file(const std::string& path) const;
  /// A move-to or home: the move from where the arm holds (or, torque off, stands) to the goal,
  /// in the shortest time the limits allow or the one asked for. Throws std::runtime_error.
  [[nodiscard]] std::unique_ptr<loop::Trajectory> plan_move(Job& job) const;
  /// A start --stream: the reference holds where the arm stands (or holds) until the first
  /// setpoint. Throws std::runtime_error.
  [[nodiscard]] std::unique_ptr<loop::Trajectory> plan_stream_start(Job& job) const;
  /// A recover: which joints are outside their limits, and that none is further out than
  /// safety.recover_max_rad. Throws std::runtime_error.
  void check_recoverable() const;
  /// The recovery move from where the arm stands, each joint outside its limits back into its
  /// goal range at safety.recover_speed_rad_s. Throws std::runtime_error.
  [[nodiscard]] std::unique_ptr<loop::Trajectory> plan_recovery(Job& job) const;
  /// The second step of a clear-fault or recover, once the loop has parked the hardware.
  void after_park(Job& job);
  /// An answer to a stop or a hold, which wait in urgent_; false for any other.
  bool answer_urgent(const loop::CommandAck& ack);
  /// A move refused while the arm still slows to its hold goes back to the queue, for a while.
  bool retry_later(const loop::CommandAck& ack);
  /// The reply to an accepted command, with what it now runs or uses noted in files_.
  nlohmann::json accepted_reply(const Job& job, const loop::CommandAck& ack);
  [[nodiscard]] long next_run() const;

  const config::DaemonConfig& config_;
  loop::ControlLoop& loop_;
  loop::CommandChannel& channel_;
  hal::JointHardware& hardware_;
  spdlog::logger& log_;
  Reply reply_;
  LatestStatus status_;
  PrepareRunFile prepare_run_file_;
  std::deque<std::unique_ptr<Job>> queued_;
  std::unique_ptr<Job> in_flight_;            ///< the one job handed over in turn
  std::vector<std::unique_ptr<Job>> urgent_;  ///< stops and holds handed over at once
  std::unique_ptr<Job> loading_;              ///< the job whose file the loader reads
  FileLoader loader_;                         ///< after loading_: stopped before it goes
  std::uint64_t next_command_id_ = 1;
  long runs_seen_ = 0;  ///< the most runs the loop has said it started
  RunFiles files_;
};

}  // namespace qarm::daemon::service

#pragma once
// The command thread: the Unix socket qarmctl talks to, and hot reload. It never runs on the
// loop thread and meets the loop only through the CommandChannel: it parses and validates
// requests, builds new laws and trajectories, hands them over, waits for the loop's answer and
// frees what the loop lets go of. A client that is malformed, oversized, slow or gone costs
// the loop nothing.

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <sys/types.h>

#include <nlohmann/json.hpp>

#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "qarm/daemon/service/command_socket.hpp"

namespace spdlog {
class logger;
}
namespace qarm::hal {
class JointHardware;
}

namespace qarm::daemon {

class ControlLoop;

class CommandServer {
 public:
  /// Queues with `loop` through `channel`; `hardware` is what clear-fault recovers. All must
  /// outlive the server.
  CommandServer(const config::DaemonConfig& config, ControlLoop& loop, CommandChannel& channel,
                TelemetryChannel& telemetry, hal::JointHardware& hardware, std::shared_ptr<spdlog::logger> logger);
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  /// Creates the socket (when configured) and starts the thread. Throws std::runtime_error
  /// naming what failed: the group, another qarmd on the socket, bind, chmod.
  void start();
  /// Ends the thread (answers what waits with an error) and removes the socket.
  void stop();
  /// From any thread (the SIGHUP handler): reload the configured gain file.
  void request_reload() noexcept;

  /// After stop(), or from tests once quiet.
  [[nodiscard]] CommandServerCounters counters() const;
  [[nodiscard]] const std::string& socket_path() const noexcept { return socket_path_; }

 private:
  struct Client;
  struct Job;

  void run() noexcept;
  void serve_once(int timeout_ms);
  void accept_clients();
  bool peer_allowed(int fd, std::string& why) const;
  void read_client(Client& client);
  void handle_lines(Client& client);
  void handle_request(Client& client, const Request& request);
  void send(Client& client, const std::string& line, bool droppable = false);
  void flush(Client& client);
  void close_client(Client& client, const char* why);
  void drain_loop();
  void start_next_job();
  void finish_job(const CommandAck& ack);
  void reply_to_job(const Job& job, const std::string& line);
  void emit_tails(std::int64_t now_ns);
  void expire_clients(std::int64_t now_ns);
  [[nodiscard]] Client* find_client(std::uint64_t id);

  nlohmann::json status_json() const;
  nlohmann::json stats_json() const;
  nlohmann::json tail_json() const;
  std::string resolve_path(const std::string& path) const;

  const config::DaemonConfig& config_;
  ControlLoop& loop_;
  CommandChannel& channel_;
  TelemetryChannel& telemetry_;
  hal::JointHardware& hardware_;
  std::shared_ptr<spdlog::logger> logger_;
  std::string socket_path_;
  std::string group_name_;
  gid_t allowed_gid_ = 0;
  int listen_fd_ = -1;
  int wake_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> reload_requested_{false};

  std::vector<std::unique_ptr<Client>> clients_;
  std::uint64_t next_client_id_ = 1;
  std::deque<std::unique_ptr<Job>> jobs_;
  std::unique_ptr<Job> in_flight_;
  std::uint64_t next_command_id_ = 1;
  LoopStatus status_;
  bool have_status_ = false;
  std::string gains_file_;
  std::string trajectory_file_;
  CommandServerCounters counters_;
};

}  // namespace qarm::daemon

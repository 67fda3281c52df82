#pragma once
// The command thread: the Unix socket qarmctl talks to, and hot reload. It never runs on the
// loop thread and meets the loop only through the CommandChannel. Its parts: the socket
// (CommandListener), one ClientConnection a client, the jobs that need the loop
// (CommandJobs) and the status it reports (status_report.hpp). A client that is malformed,
// oversized, slow or gone costs the loop nothing.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "client_connection.hpp"
#include "command_jobs.hpp"
#include "command_listener.hpp"
#include "log_text.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "qarm/daemon/service/command_socket.hpp"

namespace spdlog {
class logger;
}
namespace qarm::hal {
class JointHardware;
}

namespace qarm::daemon::service {

class CommandServer {
 public:
  /// Queues with `loop` through `channel`; `hardware` is what clear-fault recovers. All must
  /// outlive the server.
  CommandServer(const config::DaemonConfig& config, loop::ControlLoop& loop, loop::CommandChannel& channel,
                loop::TelemetryChannel& telemetry, hal::JointHardware& hardware, std::shared_ptr<spdlog::logger> logger,
                const loop::StreamChannel* stream = nullptr, CommandJobs::PrepareRunFile prepare_run_file = {});
  ~CommandServer();
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  /// Creates the socket (when configured) and starts the thread. Throws CommandSocketError
  /// naming what failed: the group, another qarmd on the socket, bind, chmod.
  void start();
  /// Ends the thread (answers what waits with an error) and removes the socket.
  void stop();
  /// From any thread (the SIGHUP handler): reload the configured gain file.
  void request_reload() noexcept;

  /// After stop(), or from tests once quiet.
  [[nodiscard]] CommandServerCounters counters() const;

 private:
  void run() noexcept;
  void serve_once(int timeout_ms);
  void accept_clients();
  /// Empty when a peer (`privileged`: root or qarmd's user) may have a slot now, having made
  /// one if need be; else why not.
  std::string make_room(bool privileged);
  void read_client(ClientConnection& client);
  void handle_lines(ClientConnection& client);
  void handle_request(ClientConnection& client, const protocol::Request& request);
  void send(ClientConnection& client, const std::string& line, bool droppable = false);
  void close_client(ClientConnection& client, const char* why);
  void reply_to(std::uint64_t client, const std::string& line);
  void drain_loop();
  void emit_tails(std::int64_t now_ns);
  void expire_clients(std::int64_t now_ns);
  [[nodiscard]] ClientConnection* find_client(std::uint64_t id);

  const config::DaemonConfig& config_;
  loop::ControlLoop& loop_;
  loop::CommandChannel& channel_;
  loop::TelemetryChannel& telemetry_;
  const loop::StreamChannel* stream_;
  std::shared_ptr<spdlog::logger> logger_;
  RateLimitedLog refusals_log_;  ///< connections refused: at most a line a second
  CommandListener listener_;
  CommandJobs jobs_;
  int wake_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> reload_requested_{false};

  std::vector<std::unique_ptr<ClientConnection>> clients_;
  std::uint64_t next_client_id_ = 1;
  loop::LoopStatus status_;
  bool have_status_ = false;
  CommandServerCounters counters_;
};

}  // namespace qarm::daemon::service

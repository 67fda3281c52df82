#pragma once
// The setpoint stream's socket (commands.stream_socket, docs/streaming.md): a Unix
// SOCK_SEQPACKET socket with the command socket's mode, group and peer rules, one client at a
// time (root or qarmd's own user take the slot from a group member). Its thread decodes each
// message, hands valid setpoints to the loop through the StreamChannel and sends the client the
// loop's state every cycle; it never blocks on the client, and a client that stops reading
// loses states, counted. Not real-time: its own thread.

#include <atomic>
#include <memory>
#include <thread>

#include "command_listener.hpp"
#include "log_text.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/stream_channel.hpp"

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

class StreamServer {
 public:
  StreamServer(const config::DaemonConfig& config, loop::StreamChannel& channel,
               std::shared_ptr<spdlog::logger> logger);
  ~StreamServer();
  StreamServer(const StreamServer&) = delete;
  StreamServer& operator=(const StreamServer&) = delete;

  /// Opens the socket (throws CommandSocketError) and starts the thread.
  void start();
  /// Ends the thread, closes the client and the socket.
  void stop() noexcept;

 private:
  void run() noexcept;
  void serve_once();
  void accept_clients();
  void read_client();
  void send_states();
  void close_client(const char* why);

  loop::StreamChannel& channel_;
  std::shared_ptr<spdlog::logger> logger_;
  RateLimitedLog refusals_log_;  ///< refused connections: a line a second at most
  RateLimitedLog clients_log_;   ///< connections and their ends
  CommandListener listener_;
  int client_ = -1;
  bool client_privileged_ = false;
  int wake_fd_ = -1;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace qarm::daemon::service

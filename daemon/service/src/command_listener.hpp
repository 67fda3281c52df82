#pragma once
// The command socket itself (docs/commands.md): a Unix stream socket with mode 0660 and the
// configured group, refused when another qarmd listens on it and replaced when one left it
// behind; and, for each connection, whether its peer may use it: root, qarmd's own user, or a
// member of the socket's group (SO_PEERCRED, SO_PEERGROUPS). Not real-time: the command thread.

#include <sys/socket.h>
#include <sys/types.h>

#include <string>

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

class CommandListener {
 public:
  /// `path` empty: no socket (SIGHUP still reloads). `group` empty: qarmd's own group. `type`
  /// SOCK_STREAM (the command socket) or SOCK_SEQPACKET (the setpoint stream); `key` names the
  /// configuration key in errors.
  CommandListener(std::string path, std::string group, int type = SOCK_STREAM, std::string key = "commands.socket");
  ~CommandListener();
  CommandListener(const CommandListener&) = delete;
  CommandListener& operator=(const CommandListener&) = delete;

  /// Creates the socket, logs where; throws CommandSocketError naming what failed: the
  /// group, the path, another qarmd on it, bind, chmod, listen.
  void open(spdlog::logger& log);
  /// Closes it and removes the file.
  void close() noexcept;
  /// The listening descriptor, -1 when there is none.
  [[nodiscard]] int fd() const noexcept { return fd_; }
  /// The next connection waiting (non-blocking, close-on-exec), or -1 when none waits. `why`
  /// is empty when its peer may use the socket, else the refusal to send it; `privileged` says
  /// whether the peer is root or qarmd's own user.
  int accept(std::string& why, bool& privileged) const;
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  [[nodiscard]] bool peer_allowed(int fd, std::string& why, bool& privileged) const;

  std::string path_;
  std::string group_;
  int type_;
  std::string key_;
  gid_t allowed_gid_ = 0;
  int fd_ = -1;
};

}  // namespace qarm::daemon::service

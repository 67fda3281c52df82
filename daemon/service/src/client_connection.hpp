#pragma once
// One client of the command socket: what it sent that is not yet a whole line, the replies it
// is owed, and what it is doing (waiting for the loop, streaming a tail, about to be closed).
// All its I/O is non-blocking: a client that is slow, silent or gone costs only itself.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace qarm::daemon::service {

struct ClientConnection {
  /// Unread replies a client may owe before it counts as not reading them [bytes].
  static constexpr std::size_t kMaxOutputBytes = 256u << 10;

  ClientConnection(std::uint64_t client_id, int socket_fd, std::int64_t now_ns, bool is_privileged)
      : id(client_id), fd(socket_fd), privileged(is_privileged), last_request_ns(now_ns) {}
  ~ClientConnection();
  ClientConnection(const ClientConnection&) = delete;
  ClientConnection& operator=(const ClientConnection&) = delete;

  /// Reads what has arrived, up to `max_pending` bytes waiting. At the end of the peer's
  /// input (a close, or a half-close with shutdown(SHUT_WR)) `input_ended` is set and the
  /// connection stays open: every whole request received before is still carried out and
  /// answered. False when the connection failed (it is closed then).
  bool receive(std::size_t max_pending, std::int64_t now_ns);
  /// The next whole line without its newline (and a trailing CR), if one has arrived;
  /// `now_ns` restarts the request timer for what follows it.
  std::optional<std::string> take_line(std::int64_t now_ns);
  /// Queues `line` and sends what it can; false, queueing nothing, when the client already owes
  /// kMaxOutputBytes.
  bool send(const std::string& line);
  /// Sends what it can without blocking; once the peer reads no more (EPIPE), what it is owed
  /// is dropped and `output_ended` set. Closes the connection once everything is sent if it is
  /// closing.
  void flush();
  /// Nothing more will come from the peer or go to it that is not already here: its input
  /// ended (or it reads no more), no request of it waits for the loop and no whole request is
  /// left unread. A tail keeps a half-closed connection open while its peer reads.
  [[nodiscard]] bool done() const noexcept;
  /// Closes the connection; with `last_try`, one more non-blocking send of what is queued.
  void close(bool last_try) noexcept;

  std::uint64_t id = 0;
  int fd = -1;
  std::string in, out;
  bool busy = false;     ///< a request waits for the loop
  bool closing = false;  ///< close once `out` is sent
  bool closed = false;
  bool input_ended = false;   ///< the peer sends no more
  bool output_ended = false;  ///< the peer reads no more
  bool tail = false;
  double tail_rate_hz = 10.0;
  std::int64_t next_tail_ns = 0;
  long last_tail_cycle = -1;
  bool privileged = false;  ///< root or qarmd's own user: may take the slot kept for them
  /// When the last whole request arrived (or the connection, before any): the idle timer.
  std::int64_t last_request_ns = 0;
  /// When the first byte of the request still without its newline arrived; 0: none pending.
  /// A request must be whole within commands.request_timeout_s of it, however it trickles in.
  std::int64_t request_started_ns = 0;
};

}  // namespace qarm::daemon::service

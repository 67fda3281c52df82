#pragma once
// A client of qarmd's command socket (docs/commands.md): one connection, lines out and lines
// in, with a read timeout. qarmctl is built on it, and so are the tests that talk to qarmd.

#include <csignal>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "qarm/daemon/protocol/command_protocol.hpp"

namespace qarm::daemon::protocol {

class CommandClient {
 public:
  /// Why read_line() returned no line.
  enum class End : std::uint8_t { None, Closed, Timeout, Interrupted, Error };

  /// Connects to the socket at `path`; reads (and sends) time out after `timeout_s`. Check
  /// connected(): error() says why not, with a hint for a person.
  CommandClient(const std::string& path, double timeout_s);
  ~CommandClient();
  CommandClient(const CommandClient&) = delete;
  CommandClient& operator=(const CommandClient&) = delete;

  [[nodiscard]] bool connected() const noexcept { return fd_ >= 0 && connected_; }
  /// Why connecting, sending or the last read failed.
  [[nodiscard]] const std::string& error() const noexcept { return error_; }
  void set_timeout(double timeout_s);

  /// Sends all of `bytes` (a request line, or anything at all); false on failure (error()).
  bool send(std::string_view bytes);
  /// The next line without its newline; nothing when qarmd closed the connection, the read
  /// timed out, `interrupted` became non-zero while waiting, or it failed (end() says which).
  std::optional<std::string> read_line(const volatile std::sig_atomic_t* interrupted = nullptr);
  [[nodiscard]] End end() const noexcept { return end_; }
  /// True once qarmd has closed the connection (within the read timeout).
  bool peer_closed();
  /// Sends `request` and reads its reply: the reply parsed, or null when none came or it was
  /// not JSON. A refusal may wait to be read with the connection closed behind it, so the
  /// reply is read even when the send failed.
  nlohmann::json request(const Request& request);
  /// The same for any JSON object (tests send what no client would).
  nlohmann::json request(const nlohmann::json& body);
  /// Sends no more (shutdown(SHUT_WR)): qarmd still carries out and answers every request sent
  /// before, then closes the connection.
  bool finish_sending() noexcept;
  void close() noexcept;

 private:
  nlohmann::json exchange(const std::string& line);

  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
  std::string error_;
  End end_ = End::None;
};

}  // namespace qarm::daemon::protocol

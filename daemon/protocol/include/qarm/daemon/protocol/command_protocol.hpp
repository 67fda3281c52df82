#pragma once
// The command socket's requests: one JSON object per line (docs/commands.md), written by
// request_line() on the client's end and read by parse_request() on qarmd's, from one table
// of commands and their arguments. Both are pure functions of their input, so they are fuzzed
// on their own.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace qarm::daemon::protocol {

/// Longest request line accepted, newline included [bytes].
inline constexpr std::size_t kMaxRequestBytes = 4096;
/// The tail rate's range [Hz]: at most one line per LoopStatus the loop publishes.
inline constexpr double kMinTailRateHz = 0.1;
inline constexpr double kMaxTailRateHz = 50.0;

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct Request {
  enum class Kind { Status, Start, Stop, Hold, ClearFault, Reload, Stats, Tail, MoveTo, Home, Recover };
  Kind kind = Kind::Status;
  nlohmann::json id;             ///< echoed in the reply when given
  std::string path;              ///< start: trajectory file; reload: gain file; empty: the configured one
  double rate_hz = 10.0;         ///< tail
  std::vector<double> goal_rad;  ///< move-to: one angle per joint
  double duration_s = 0.0;       ///< move-to, home: 0 for the shortest the limits allow
  bool stream = false;           ///< start: the reference comes from the setpoint stream
  /// start: the payload the operator declares [kg]; none: the trajectory file's, or none at all
  std::optional<double> payload_kg;
};

/// The most joints a move-to may name, and its longest duration [s].
inline constexpr std::size_t kMaxGoalJoints = 8;
inline constexpr double kMaxMoveDurationS = 3600.0;
/// The heaviest payload a start may declare at all [kg]; the robot file's rating decides.
inline constexpr double kMaxPayloadKg = 10.0;

/// The command's name: "status", "clear-fault", ...
std::string_view to_string(Request::Kind kind) noexcept;
/// The command a name names, if any.
std::optional<Request::Kind> parse_kind(std::string_view name) noexcept;

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct ParsedRequest {
  bool ok = false;
  Request request;
  std::string error;  ///< why not, when !ok
};

/// One request line (without its newline). Never throws.
ParsedRequest parse_request(std::string_view line);

/// `request` as the line a client sends, its newline included: the command, its arguments when
/// they have a value (a file name, the tail rate, a goal, a duration), and the id when there is one.
/// parse_request() reads back the same request.
std::string request_line(const Request& request);

/// {"ok": false, "error": message} (with the id when known), as one line with its newline.
/// `reason`, where given, is the loop's reason name for a refused command ("start_no_velocity_room").
std::string error_line(std::string_view message, const nlohmann::json& id = nullptr, std::string_view reason = {});
/// `body` with "ok": true (and the id) added, as one line with its newline.
std::string reply_line(nlohmann::json body, const nlohmann::json& id = nullptr);

}  // namespace qarm::daemon::protocol

#pragma once
// Text a client chose (a path, a request's words) goes into the log only escaped, so no client
// can end a log line early and forge the next: the C0 controls, DEL and the backslash become
// \xNN; the C1 controls (U+0080 to U+009F, NEL among them) and the line and paragraph
// separators U+2028 and U+2029, which log viewers and Python's splitlines() also break lines at,
// become \uNNNN; a byte that is not part of well-formed UTF-8 becomes \xNN (read as Latin-1,
// 0x85 alone would be NEL). Every other character, é or 漢 included, is kept.
// RateLimitedLog keeps what many clients can make qarmd say to one line a second.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

std::string escape_for_log(std::string_view text);

/// One kind of log line (a refused connection, say) at most once a second on average, however
/// fast its occasions come, after a first burst of `burst` lines; the next line logged says how
/// many were not. Not thread-safe: one thread's.
class RateLimitedLog {
 public:
  enum class Level : std::uint8_t { Info, Warning };
  explicit RateLimitedLog(std::shared_ptr<spdlog::logger> logger, Level level = Level::Warning, int burst = 1)
      : logger_(std::move(logger)), level_(level), burst_(burst), tokens_(burst) {}
  /// Logs `text` (already escaped where a client chose it), unless the second's allowance is
  /// spent; `now_ns` is CLOCK_MONOTONIC.
  void log(const std::string& text, std::int64_t now_ns);
  /// Occasions not logged since the last line.
  [[nodiscard]] long unlogged() const noexcept { return unlogged_; }

 private:
  std::shared_ptr<spdlog::logger> logger_;
  Level level_;
  int burst_;
  double tokens_;
  std::int64_t last_ns_ = 0;
  bool started_ = false;
  long unlogged_ = 0;
};

}  // namespace qarm::daemon::service

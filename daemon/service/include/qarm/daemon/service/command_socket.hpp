#pragma once
// What the rest of the program sees of the command socket (docs/commands.md): why it could
// not be set up, and what it counted.

#include <stdexcept>

namespace qarm::daemon::service {

/// The command socket cannot be set up: no such group, another qarmd on it, bind or chmod.
class CommandSocketError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CommandServerCounters {
  long accepted = 0;  ///< connections let in
  long refused = 0;   ///< connections refused: credentials, or too many clients
  long requests = 0;
  long malformed = 0;           ///< requests that did not parse
  long oversized = 0;           ///< lines longer than kMaxRequestBytes
  long timed_out = 0;           ///< clients closed for silence inside or before a request
  long slow_readers = 0;        ///< clients closed because they did not read their replies
  long tail_lines_dropped = 0;  ///< tail lines a slow tail reader missed
  long evicted = 0;             ///< idle clients closed to let root or qarmd's user in
};

}  // namespace qarm::daemon::service

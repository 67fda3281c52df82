// The tools' main(): an exception that nothing below handled becomes a message and an exit
// status, never std::terminate (CLI set-up, the logger's sinks, out of memory).
#pragma once

#include <cstdio>
#include <exception>

namespace qarm::daemon::apps {

/// Returns body()'s exit status; if an exception escapes it, prints "<tool>: <what>" on
/// stderr and returns `status`.
template <typename Body>
int guarded_main(const char* tool, int status, Body&& body) noexcept {
  try {
    return body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: an unknown exception ended it\n", tool);
  }
  return status;
}

}  // namespace qarm::daemon::apps

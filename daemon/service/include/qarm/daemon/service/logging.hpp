#pragma once
// qarmd's log: asynchronous spdlog, to the journal when systemd runs it (JOURNAL_STREAM set),
// else to stderr. The loop never logs; its events reach the log through a queue.

#include <memory>

namespace spdlog {
class logger;
}

namespace qarm::daemon::service {

/// Whether stderr is connected to the journal (systemd sets JOURNAL_STREAM for it).
bool journal_requested();

/// The daemon's logger; `journal` picks the journal sink. Call once, before the threads start.
std::shared_ptr<spdlog::logger> make_logger(bool journal);

}  // namespace qarm::daemon::service

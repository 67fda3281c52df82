#pragma once
// The files qarmd writes (telemetry CSVs, summary.json) are created anew, never opened through
// what already stands at their name: whatever is there (last run's file, or a symbolic link
// someone with write access to the directory planted) is unlinked, and the file is created
// with O_CREAT | O_EXCL | O_NOFOLLOW, so a link's target is never written.

#include <string>

namespace qarm::daemon::telemetry {

/// A new file at `path`, mode 0640, open for writing; throws std::runtime_error naming the
/// path and the cause (a directory there, a name another user owns in a sticky directory, a
/// link planted again between the unlink and the create).
int create_output_file(const std::string& path);

/// `text` into a new file at `path` (create_output_file); throws std::runtime_error.
void write_output_file(const std::string& path, const std::string& text);

/// `text` into `path` at once: written whole into `path`.part (create_output_file), then
/// renamed over `path`, so a reader (or a kill) finds the old file or the new one, never half of
/// one; whatever stood at `path`, a link included, is replaced, not followed. Throws
/// std::runtime_error.
void replace_output_file(const std::string& path, const std::string& text);

}  // namespace qarm::daemon::telemetry

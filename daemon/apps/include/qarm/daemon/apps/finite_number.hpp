#pragma once
// A command-line number must be finite: CLI11's ranges compare, and NaN passes every
// comparison, so `--duration nan` would go through CLI::Range(1e-3, 3600) and be dropped later.

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <string>

namespace qarm::daemon::apps {

/// Refuses a value that is not a finite number (nan, inf, 1e999); chain it before a range.
inline CLI::Validator finite_number() {
  return CLI::Validator(
      [](const std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0' || !std::isfinite(v)) return "must be a finite number, not " + text;
        return {};
      },
      "FINITE");
}

}  // namespace qarm::daemon::apps

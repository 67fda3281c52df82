#pragma once
// Text a client chose (a path, a request's words) goes into the log only escaped: a control
// character becomes \xNN, so no client can end a log line early and forge the next one.

#include <array>
#include <cstdio>
#include <string>
#include <string_view>

namespace qarm::daemon {

inline std::string escape_for_log(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto byte = static_cast<unsigned char>(ch);
    if (byte < 0x20 || byte == 0x7f || ch == '\\') {
      std::array<char, 5> code{};
      std::snprintf(code.data(), code.size(), "\\x%02x", byte);
      out += code.data();
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace qarm::daemon

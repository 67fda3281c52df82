#pragma once
// The small text parsing the fake's environment, fault specifications and card-specific options
// share. Not for the cycle: hil_read and hil_write_other parse nothing.

#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace qarm::fake_hil {

/// `text` without leading and trailing blanks.
inline std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

/// `text` in single quotes, for a message.
inline std::string quoted(std::string_view text) {
  std::string q;
  q.reserve(text.size() + 2);
  q.append(1, '\'').append(text).append(1, '\'');
  return q;
}

/// The pieces of `text` between `separator`s, each trimmed (empty pieces kept).
inline std::vector<std::string_view> split(std::string_view text, char separator) {
  std::vector<std::string_view> pieces;
  std::size_t start = 0;
  while (true) {
    const auto end = text.find(separator, start);
    pieces.push_back(trim(text.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start)));
    if (end == std::string_view::npos) return pieces;
    start = end + 1;
  }
}

/// A finite decimal number taking the whole of `text`.
inline bool parse_number(std::string_view text, double& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return !text.empty() && error == std::errc() && end == text.data() + text.size() && std::isfinite(value);
}

/// A decimal integer taking the whole of `text`.
inline bool parse_integer(std::string_view text, long& value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return !text.empty() && error == std::errc() && end == text.data() + text.size();
}

}  // namespace qarm::fake_hil

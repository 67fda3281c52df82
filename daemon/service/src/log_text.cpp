#include "log_text.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cstdio>

namespace qarm::daemon::service {
namespace {

/// \xNN for a byte, \uNNNN for a code point.
void append_escape(std::string& out, bool code_point, unsigned value) {
  std::array<char, 8> code{};
  if (code_point) {
    std::snprintf(code.data(), code.size(), "\\u%04x", value);
  } else {
    std::snprintf(code.data(), code.size(), "\\x%02x", value);
  }
  out += code.data();
}

bool continuation(unsigned char byte) { return (byte & 0xC0U) == 0x80U; }

/// The length of the well-formed UTF-8 sequence starting at text[i] (2 to 4), and its code
/// point; 0 when there is none there (a stray or missing continuation byte, an overlong form, a
/// surrogate, a code point past U+10FFFF).
std::size_t utf8_sequence(std::string_view text, std::size_t i, std::uint32_t& code_point) {
  const auto at = [&](std::size_t k) { return static_cast<unsigned char>(text[i + k]); };
  const unsigned char lead = at(0);
  std::size_t length = 0;
  std::uint32_t cp = 0;
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
    cp = lead & 0x1FU;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    cp = lead & 0x0FU;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    cp = lead & 0x07U;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  for (std::size_t k = 1; k < length; ++k) {
    if (!continuation(at(k))) return 0;
    cp = (cp << 6U) | (at(k) & 0x3FU);
  }
  const bool overlong = (length == 3 && cp < 0x800) || (length == 4 && cp < 0x10000);
  const bool surrogate = cp >= 0xD800 && cp <= 0xDFFF;
  if (overlong || surrogate || cp > 0x10FFFF) return 0;
  code_point = cp;
  return length;
}

}  // namespace

std::string escape_for_log(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto byte = static_cast<unsigned char>(text[i]);
    if (byte < 0x80) {
      if (byte < 0x20 || byte == 0x7f || byte == '\\') {
        append_escape(out, false, byte);
      } else {
        out += static_cast<char>(byte);
      }
      ++i;
      continue;
    }
    std::uint32_t cp = 0;
    const std::size_t length = utf8_sequence(text, i, cp);
    if (length == 0) {
      append_escape(out, false, byte);
      ++i;
      continue;
    }
    if ((cp >= 0x80 && cp <= 0x9F) || cp == 0x2028 || cp == 0x2029) {
      append_escape(out, true, cp);
    } else {
      out.append(text.substr(i, length));
    }
    i += length;
  }
  return out;
}

void RateLimitedLog::log(const std::string& text, std::int64_t now_ns) {
  if (started_) tokens_ = std::min<double>(burst_, tokens_ + static_cast<double>(now_ns - last_ns_) * 1e-9);
  started_ = true;
  last_ns_ = now_ns;
  if (tokens_ < 1.0) {
    ++unlogged_;
    return;
  }
  tokens_ -= 1.0;
  const auto level = level_ == Level::Info ? spdlog::level::info : spdlog::level::warn;
  if (unlogged_ > 0) {
    logger_->log(level, "{} ({} more since the last such line)", text, unlogged_);
  } else {
    logger_->log(level, "{}", text);
  }
  unlogged_ = 0;
}

}  // namespace qarm::daemon::service

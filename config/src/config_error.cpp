#include "qarm/config/config_error.hpp"

#include <utility>

namespace qarm::config {
namespace {

std::string format(const std::string& file, int line, int column, const std::string& key, const std::string& rule,
                   const std::string& value) {
  std::string message;
  message.append(file);
  if (line > 0) {
    message.append(":").append(std::to_string(line)).append(":").append(std::to_string(column));
  }
  message.append(": ");
  if (!key.empty()) message.append("key '").append(key).append("': ");
  message.append(rule);
  if (!value.empty()) message.append(" (got ").append(value).append(")");
  return message;
}

}  // namespace

ConfigError::ConfigError(std::string file, int line, int column, std::string key, std::string rule, std::string value,
                         std::string safe_key, std::string safe_rule)
    : std::runtime_error(format(file, line, column, key, rule, value)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)),
      rule_(std::move(rule)),
      value_(std::move(value)),
      safe_key_(std::move(safe_key)),
      safe_rule_(std::move(safe_rule)) {}

std::string ConfigError::redacted() const {
  return format(file_, line_, column_, safe_key_.empty() ? key_ : safe_key_, safe_rule_.empty() ? rule_ : safe_rule_,
                "");
}

}  // namespace qarm::config

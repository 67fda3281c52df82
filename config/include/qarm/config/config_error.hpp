#pragma once
// The one exception configuration throws: where (file:line:column), which key, what rule.

#include <stdexcept>
#include <string>

namespace qarm::config {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, int line, int column, std::string key, std::string rule, std::string value);

  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] int line() const noexcept { return line_; }      ///< 1-based, 0 if unknown
  [[nodiscard]] int column() const noexcept { return column_; }  ///< 1-based, 0 if unknown
  [[nodiscard]] const std::string& key() const noexcept { return key_; }
  [[nodiscard]] const std::string& rule() const noexcept { return rule_; }
  [[nodiscard]] const std::string& value() const noexcept { return value_; }

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
  std::string rule_;
  std::string value_;
};

}  // namespace qarm::config

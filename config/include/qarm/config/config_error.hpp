#pragma once
// The one exception configuration throws: where (file:line:column), which key, what rule.

#include <stdexcept>
#include <string>

namespace qarm::config {

class ConfigError : public std::runtime_error {
 public:
  /// `safe_key` and `safe_rule`, when given, say the same without any text taken from the file
  /// (an unknown key's name, a neighbouring key quoted as a likely misspelling); redacted()
  /// uses them.
  ConfigError(std::string file, int line, int column, std::string key, std::string rule, std::string value,
              std::string safe_key = {}, std::string safe_rule = {});

  [[nodiscard]] const std::string& file() const noexcept { return file_; }
  [[nodiscard]] int line() const noexcept { return line_; }      ///< 1-based, 0 if unknown
  [[nodiscard]] int column() const noexcept { return column_; }  ///< 1-based, 0 if unknown
  [[nodiscard]] const std::string& key() const noexcept { return key_; }
  [[nodiscard]] const std::string& rule() const noexcept { return rule_; }
  [[nodiscard]] const std::string& value() const noexcept { return value_; }
  /// The message without a byte of the file's content: file, line, column, the key path as
  /// the schema names it, and the rule. What a client that named the file is told.
  [[nodiscard]] std::string redacted() const;

 private:
  std::string file_;
  int line_;
  int column_;
  std::string key_;
  std::string rule_;
  std::string value_;
  std::string safe_key_;
  std::string safe_rule_;
};

}  // namespace qarm::config

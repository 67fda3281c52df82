#pragma once
// A declared-schema reader over yaml-cpp: every key is read with its type and rule, unknown or
// repeated keys are refused, and every failure is a ConfigError naming file:line:column.

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "qarm/config/config_error.hpp"
#include "qarm/controller/enum_names.hpp"

namespace qarm::config {

/// A numeric rule: optional lower and upper bounds, and whether +-infinity is allowed.
struct Rule {
  std::optional<double> min;
  bool min_inclusive = true;
  std::optional<double> max;
  bool max_inclusive = true;
  bool allow_infinity = false;
  std::string extra;  ///< replaces the generated text, for rules bounds cannot say

  [[nodiscard]] bool accepts(double v) const;
  [[nodiscard]] std::string describe(bool integer = false) const;
  /// The bounds alone, as docs/configuration.md's rule column writes them: "in [10, 10000]",
  /// "> 1", ">= 0, or .inf"; empty for any finite number.
  [[nodiscard]] std::string terse() const;
};

Rule finite();
Rule positive();
Rule non_negative();
Rule greater_than(double bound);
Rule at_least(double bound);
Rule in_range(double lo, double hi);
Rule positive_or_infinity();

/// The largest configuration, gain, robot or trajectory file read [bytes].
inline constexpr long kMaxConfigFileBytes = 1L << 20;

/// Parses a file; a syntax error becomes a ConfigError at its line and column. Only a regular
/// file of at most kMaxConfigFileBytes is read; anything else (a FIFO, a device, a directory, a
/// larger file) is refused before it is read, and never blocks.
YAML::Node load_yaml_file(const std::string& path);
/// The text load_yaml_file parses.
std::string read_config_file(const std::string& path);
/// Reads the regular file open on `fd` (closed here) with load_yaml_file's rules; a read still
/// going at `deadline_ns` (CLOCK_MONOTONIC, 0: none) is refused. Throws ConfigError.
std::string read_config_text(int fd, const std::string& path, std::int64_t deadline_ns);
/// CLOCK_MONOTONIC now [ns], the clock of read_config_text's deadline.
std::int64_t monotonic_ns();
/// Parses text read from `path`; a syntax error becomes a ConfigError at its line and column.
YAML::Node parse_yaml_text(const std::string& text, const std::string& path);

/// Throws ConfigError at `node`; `safe_key` and `safe_rule` say it without the file's text
/// (ConfigError::redacted()) where `key` or `rule` quote it.
[[noreturn]] void fail_at(const std::string& file, const YAML::Node& node, const std::string& key,
                          const std::string& rule, const std::string& value, const std::string& safe_key = {},
                          const std::string& safe_rule = {});
std::string describe_value(const YAML::Node& node);

class MapReader {
 public:
  /// `path` is the dotted key of this map inside the file ("" for the top level).
  MapReader(const YAML::Node& node, std::string file, std::string path);

  double number(std::string_view key, const Rule& rule);
  double number_or(std::string_view key, double fallback, const Rule& rule);
  std::int64_t integer(std::string_view key, const Rule& rule);
  std::int64_t integer_or(std::string_view key, std::int64_t fallback, const Rule& rule);
  bool boolean_or(std::string_view key, bool fallback);
  std::string text(std::string_view key);
  std::string text_or(std::string_view key, const std::string& fallback);
  /// A list of `min_count` to `max_count` non-empty strings; absent reads as `fallback`.
  std::vector<std::string> texts_or(std::string_view key, const std::vector<std::string>& fallback,
                                    std::size_t min_count, std::size_t max_count);
  /// One of `allowed`; `fallback` empty means the key is required.
  std::string choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                     std::string_view fallback = {});
  std::string choice(std::string_view key, const std::vector<std::string_view>& allowed, std::string_view fallback);
  /// One of the names of `names`, as its value; `fallback` when the key is absent (none: the
  /// key is required).
  template <class E, std::size_t N>
  E choice(std::string_view key, const controller::EnumNames<E, N>& names,
           std::optional<std::type_identity_t<E>> fallback) {
    std::vector<std::string_view> allowed;
    for (const auto& n : names) allowed.push_back(n.name);
    const std::string name = choice(key, allowed, fallback ? controller::name_in(names, *fallback) : "");
    return *controller::value_in(names, name);
  }
  /// Exactly `count` numbers, each checked; a single scalar is repeated for every entry when
  /// `broadcast` is set (per-joint values that are all the same).
  std::vector<double> numbers(std::string_view key, std::size_t count, const Rule& rule, bool broadcast = false);
  /// One number, or a list of numbers (one per joint, its length checked by the caller); an
  /// absent key reads as `fallback`.
  std::vector<double> number_or_list(std::string_view key, const std::vector<double>& fallback, const Rule& rule);
  /// As numbers(), but an absent key reads as all zeros.
  std::vector<double> numbers_or_zero(std::string_view key, std::size_t count, const Rule& rule);
  std::array<double, 3> vector3(std::string_view key, const Rule& rule);
  MapReader map(std::string_view key);
  /// A map that may be absent: absent reads as an empty map.
  MapReader map_or_empty(std::string_view key);
  /// The entries of a required sequence, each as a map.
  std::vector<MapReader> map_sequence(std::string_view key, std::size_t min_count, std::size_t max_count);

  [[nodiscard]] bool has(std::string_view key) const;
  /// Fails at `key` (or at this map when absent) with `rule`; for checks across keys.
  [[noreturn]] void fail(std::string_view key, const std::string& rule) const;
  /// Refuses keys this schema did not read. Call after reading every key.
  void finish() const;

  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string key_path(std::string_view key) const;
  [[nodiscard]] const YAML::Node& node() const { return node_; }

 private:
  YAML::Node required(std::string_view key);
  YAML::Node optional(std::string_view key);
  double scalar_number(const YAML::Node& n, const std::string& key, const Rule& rule) const;

  YAML::Node node_;
  std::string file_;
  std::string path_;
  std::set<std::string, std::less<>> read_;
};

}  // namespace qarm::config

#include "yaml_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <limits>
#include <sstream>

#include "parsed_file.hpp"

namespace qarm::config {

std::int64_t monotonic_ns() {
  timespec now{};
  ::clock_gettime(CLOCK_MONOTONIC, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000 + now.tv_nsec;
}

namespace {

std::string format_number(double v) {
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}

}  // namespace

bool Rule::accepts(double v) const {
  if (std::isnan(v)) return false;
  if (std::isinf(v)) {
    if (!allow_infinity) return false;
    if (v < 0 && min) return false;
    return v < 0 || !max;
  }
  if (min && (min_inclusive ? v < *min : v <= *min)) return false;
  if (max && (max_inclusive ? v > *max : v >= *max)) return false;
  return true;
}

std::string Rule::describe(bool integer) const {
  if (!extra.empty()) return extra;
  std::string kind = integer ? "an integer" : (allow_infinity ? "a number" : "a finite number");
  std::string text = "must be " + kind;
  if (min && max) {
    text += std::string(" in ") + (min_inclusive ? "[" : "(") + format_number(*min) + ", " + format_number(*max) +
            (max_inclusive ? "]" : ")");
  } else if (min) {
    text += std::string(min_inclusive ? " >= " : " > ") + format_number(*min);
  } else if (max) {
    text += std::string(max_inclusive ? " <= " : " < ") + format_number(*max);
  }
  if (allow_infinity) text += " or .inf";
  return text;
}

std::string Rule::terse() const {
  std::string text;
  if (min && max) {
    text = std::string("in ") + (min_inclusive ? "[" : "(") + format_number(*min) + ", " + format_number(*max) +
           (max_inclusive ? "]" : ")");
  } else if (min) {
    text = std::string(min_inclusive ? ">= " : "> ") + format_number(*min);
  } else if (max) {
    text = std::string(max_inclusive ? "<= " : "< ") + format_number(*max);
  }
  if (allow_infinity) text += text.empty() ? "`.inf` allowed" : ", or `.inf`";
  return text;
}

Rule finite() { return {}; }
Rule positive() { return {0.0, false, std::nullopt, true, false, {}}; }
Rule non_negative() { return {0.0, true, std::nullopt, true, false, {}}; }
Rule greater_than(double bound) { return {bound, false, std::nullopt, true, false, {}}; }
Rule at_least(double bound) { return {bound, true, std::nullopt, true, false, {}}; }
Rule in_range(double lo, double hi) { return {lo, true, hi, true, false, {}}; }
Rule positive_or_infinity() { return {0.0, false, std::nullopt, true, true, {}}; }

std::string read_config_text(int fd, const std::string& path, std::int64_t deadline_ns) {
  std::string text;
  const char* refused = nullptr;
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    refused = "cannot be read";
  } else if (S_ISDIR(st.st_mode)) {
    refused = "is a directory, not a file";
  } else if (!S_ISREG(st.st_mode)) {
    refused = "is not a regular file (a FIFO, device or socket is never read)";
  } else if (st.st_size > kMaxConfigFileBytes) {
    refused = "is larger than 1 MiB, the most a configuration file may be";
  } else {
    std::array<char, 65536> buffer{};
    for (;;) {
      if (deadline_ns > 0 && monotonic_ns() > deadline_ns) {
        refused = "was not read within its deadline";
        break;
      }
      const ssize_t got = ::read(fd, buffer.data(), buffer.size());
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) {
        refused = "cannot be read";
        break;
      }
      if (got == 0) break;
      text.append(buffer.data(), static_cast<std::size_t>(got));
      if (text.size() > static_cast<std::size_t>(kMaxConfigFileBytes)) {
        refused = "is larger than 1 MiB, the most a configuration file may be";
        break;
      }
    }
  }
  ::close(fd);
  if (refused != nullptr) throw ConfigError(path, 0, 0, "", refused, "");
  return text;
}

YAML::Node parse_yaml_text(const std::string& text, const std::string& path) {
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsDefined() || root.IsNull()) throw ConfigError(path, 0, 0, "", "file is empty", "");
    return root;
  } catch (const YAML::Exception& e) {
    // A few of yaml-cpp's messages end in a character of the text ("unknown escape
    // character: x"); the redacted form keeps the message up to its colon.
    const std::string safe = e.msg.substr(0, e.msg.find(':'));
    throw ConfigError(path, e.mark.line + 1, e.mark.column + 1, "", "YAML syntax: " + e.msg, "", "",
                      "YAML syntax: " + safe);
  }
}

YAML::Node load_yaml_file(const std::string& path) { return parse_yaml_text(read_config_file(path), path); }

YAML::Node node_at(const YAML::Node& root, std::initializer_list<std::string_view> keys) {
  YAML::Node node;
  node.reset(root);  // reset, never operator=, which would write into the tree
  for (const std::string_view key : keys) {
    const YAML::Node& current = node;  // const: a lookup never inserts
    YAML::Node next;
    if (!key.empty() && key.front() == '#') {
      const std::size_t index = std::stoul(std::string(key.substr(1)));
      if (!current.IsSequence() || index >= current.size()) return YAML::Node(YAML::NodeType::Undefined);
      next.reset(current[index]);
    } else {
      if (!current.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
      // A missing key gives yaml-cpp's invalid node, which reset() would throw on.
      const YAML::Node child = current[std::string(key)];
      if (!child.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
      next.reset(child);
    }
    node.reset(next);
  }
  return node;
}

std::string read_config_file(const std::string& path) {
  // Opened without blocking and checked before a byte is read: a FIFO, device or socket named
  // here is refused at once instead of hanging the reader, and a file is read only up to
  // kMaxConfigFileBytes.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);  // NOLINT(cppcoreguidelines-pro-type-vararg)
  if (fd < 0) {
    throw ConfigError(path, 0, 0, "", errno == ENOENT ? "file does not exist" : "cannot be read", "");
  }
  return read_config_text(fd, path, 0);
}

std::string describe_value(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a list of " + std::to_string(node.size());
  return "a map";
}

void fail_at(const std::string& file, const YAML::Node& node, const std::string& key, const std::string& rule,
             const std::string& value, const std::string& safe_key, const std::string& safe_rule) {
  const YAML::Mark mark = node.IsDefined() ? node.Mark() : YAML::Mark::null_mark();
  const bool known = mark.line >= 0 && !mark.is_null();
  throw ConfigError(file, known ? mark.line + 1 : 0, known ? mark.column + 1 : 0, key, rule, value, safe_key,
                    safe_rule);
}

MapReader::MapReader(const YAML::Node& node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    fail_at(file_, node_, path_.empty() ? "(top level)" : path_, "must be a map of keys", describe_value(node_));
  }
}

std::string MapReader::key_path(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool MapReader::has(std::string_view key) const { return node_[std::string(key)].IsDefined(); }

namespace {

// Levenshtein distance, to point at a likely misspelling of a required key.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

}  // namespace

YAML::Node MapReader::optional(std::string_view key) {
  read_.emplace(key);
  const YAML::Node& lookup = node_;  // const access: never inserts the key
  YAML::Node value = lookup[std::string(key)];
  if (value.IsDefined() && value.IsNull()) {
    // No key of any schema takes an empty value; yaml-cpp places an empty value's mark on
    // the next line, so report at the key itself.
    for (const auto& entry : node_) {
      if (entry.first.IsScalar() && entry.first.Scalar() == key) {
        fail_at(file_, entry.first, key_path(key), "has no value", "");
      }
    }
    fail_at(file_, node_, key_path(key), "has no value", "");
  }
  return value;
}

YAML::Node MapReader::required(std::string_view key) {
  YAML::Node n = optional(key);
  if (n.IsDefined()) return n;
  for (const auto& entry : node_) {
    if (!entry.first.IsScalar()) continue;
    const std::string& present = entry.first.Scalar();
    // Short keys (K1, Kd, Bd) are too alike to guess between.
    if (key.size() >= 5 && !read_.contains(present) && edit_distance(present, key) <= 2) {
      fail_at(file_, entry.first, key_path(key),
              "is required; '" + present + "' is not a known key here, a misspelling?", "", "",
              "is required; the key on this line is not a known key here, a misspelling?");
    }
  }
  fail_at(file_, node_, key_path(key), "is required", "");
}

void MapReader::fail(std::string_view key, const std::string& rule) const {
  const YAML::Node& lookup = node_;
  const YAML::Node n = lookup[std::string(key)];
  fail_at(file_, n.IsDefined() ? n : node_, key_path(key), rule, n.IsDefined() ? describe_value(n) : "");
}

double MapReader::scalar_number(const YAML::Node& n, const std::string& key, const Rule& rule) const {
  double v = std::numeric_limits<double>::quiet_NaN();
  if (!n.IsScalar()) fail_at(file_, n, key, rule.describe(), describe_value(n));
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail_at(file_, n, key, rule.describe(), describe_value(n));
  }
  if (!rule.accepts(v)) fail_at(file_, n, key, rule.describe(), describe_value(n));
  return v;
}

double MapReader::number(std::string_view key, const Rule& rule) {
  return scalar_number(required(key), key_path(key), rule);
}

double MapReader::number_or(std::string_view key, double fallback, const Rule& rule) {
  const YAML::Node n = optional(key);
  return n.IsDefined() ? scalar_number(n, key_path(key), rule) : fallback;
}

std::int64_t MapReader::integer(std::string_view key, const Rule& rule) {
  const YAML::Node n = required(key);
  std::int64_t v = 0;
  try {
    if (!n.IsScalar()) throw YAML::Exception(n.Mark(), "not a scalar");
    v = n.as<std::int64_t>();
  } catch (const YAML::Exception&) {
    fail_at(file_, n, key_path(key), rule.describe(true), describe_value(n));
  }
  if (!rule.accepts(static_cast<double>(v))) {
    fail_at(file_, n, key_path(key), rule.describe(true), describe_value(n));
  }
  return v;
}

std::int64_t MapReader::integer_or(std::string_view key, std::int64_t fallback, const Rule& rule) {
  return has(key) ? integer(key, rule) : (read_.emplace(key), fallback);
}

bool MapReader::boolean_or(std::string_view key, bool fallback) {
  const YAML::Node n = optional(key);
  if (!n.IsDefined()) return fallback;
  try {
    if (n.IsScalar()) return n.as<bool>();
  } catch (const YAML::Exception&) {
  }
  fail_at(file_, n, key_path(key), "must be true or false", describe_value(n));
}

std::string MapReader::text(std::string_view key) {
  const YAML::Node n = required(key);
  if (!n.IsScalar() || n.Scalar().empty()) {
    fail_at(file_, n, key_path(key), "must be a non-empty string", describe_value(n));
  }
  return n.Scalar();
}

std::string MapReader::text_or(std::string_view key, const std::string& fallback) {
  return has(key) ? text(key) : (read_.emplace(key), fallback);
}

std::vector<std::string> MapReader::texts_or(std::string_view key, const std::vector<std::string>& fallback,
                                             std::size_t min_count, std::size_t max_count) {
  const YAML::Node n = optional(key);
  if (!n.IsDefined()) return fallback;
  const std::string name = key_path(key);
  const std::string rule =
      "must be a list of " + std::to_string(min_count) + " to " + std::to_string(max_count) + " non-empty strings";
  if (!n.IsSequence() || n.size() < min_count || n.size() > max_count) fail_at(file_, n, name, rule, describe_value(n));
  std::vector<std::string> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar() || n[i].Scalar().empty()) {
      fail_at(file_, n[i], name + "[" + std::to_string(i) + "]", "must be a non-empty string", describe_value(n[i]));
    }
    out.push_back(n[i].Scalar());
  }
  return out;
}

std::string MapReader::choice(std::string_view key, std::initializer_list<std::string_view> allowed,
                              std::string_view fallback) {
  return choice(key, std::vector<std::string_view>(allowed), fallback);
}

std::string MapReader::choice(std::string_view key, const std::vector<std::string_view>& allowed,
                              std::string_view fallback) {
  std::string options;
  for (std::string_view a : allowed) options += (options.empty() ? "" : ", ") + std::string(a);
  const std::string rule = "must be one of: " + options;
  if (!has(key) && !fallback.empty()) {
    read_.emplace(key);
    return std::string(fallback);
  }
  const YAML::Node n = required(key);
  if (n.IsScalar()) {
    for (std::string_view a : allowed) {
      if (n.Scalar() == a) return n.Scalar();
    }
  }
  fail_at(file_, n, key_path(key), rule, describe_value(n));
}

std::vector<double> MapReader::numbers(std::string_view key, std::size_t count, const Rule& rule, bool broadcast) {
  const YAML::Node n = required(key);
  const std::string name = key_path(key);
  if (broadcast && n.IsScalar()) return std::vector<double>(count, scalar_number(n, name, rule));
  if (!n.IsSequence() || n.size() != count) {
    fail_at(file_, n, name,
            "must be a list of " + std::to_string(count) + " numbers (one per joint" +
                std::string(broadcast ? ", or one number for all" : "") + ")",
            describe_value(n));
  }
  std::vector<double> out;
  out.reserve(count);
  for (std::size_t i = 0; i < count; ++i) {
    out.push_back(scalar_number(n[i], name + "[" + std::to_string(i) + "]", rule));
  }
  return out;
}

std::vector<double> MapReader::number_or_list(std::string_view key, const std::vector<double>& fallback,
                                              const Rule& rule) {
  const YAML::Node n = optional(key);
  if (!n.IsDefined()) return fallback;
  const std::string name = key_path(key);
  if (n.IsScalar()) return {scalar_number(n, name, rule)};
  if (!n.IsSequence() || n.size() == 0) {
    fail_at(file_, n, name, "must be a number, or a list of numbers (one per joint)", describe_value(n));
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.push_back(scalar_number(n[i], name + "[" + std::to_string(i) + "]", rule));
  }
  return out;
}

std::vector<double> MapReader::numbers_or_zero(std::string_view key, std::size_t count, const Rule& rule) {
  if (has(key)) return numbers(key, count, rule);
  read_.emplace(key);
  return std::vector<double>(count, 0.0);
}

std::array<double, 3> MapReader::vector3(std::string_view key, const Rule& rule) {
  const YAML::Node n = required(key);
  const std::string name = key_path(key);
  if (!n.IsSequence() || n.size() != 3) {
    fail_at(file_, n, name, "must be a list of 3 numbers [x, y, z]", describe_value(n));
  }
  return {scalar_number(n[0], name + "[0]", rule), scalar_number(n[1], name + "[1]", rule),
          scalar_number(n[2], name + "[2]", rule)};
}

MapReader MapReader::map(std::string_view key) { return MapReader(required(key), file_, key_path(key)); }

MapReader MapReader::map_or_empty(std::string_view key) {
  const YAML::Node n = optional(key);
  return MapReader(n.IsDefined() ? n : YAML::Node(YAML::NodeType::Map), file_, key_path(key));
}

std::vector<MapReader> MapReader::map_sequence(std::string_view key, std::size_t min_count, std::size_t max_count) {
  const YAML::Node n = required(key);
  const std::string name = key_path(key);
  if (!n.IsSequence() || n.size() < min_count || n.size() > max_count) {
    fail_at(file_, n, name,
            "must be a list of " + std::to_string(min_count) + " to " + std::to_string(max_count) + " entries",
            describe_value(n));
  }
  std::vector<MapReader> out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.emplace_back(n[i], file_, name + "[" + std::to_string(i) + "]");
  }
  return out;
}

void MapReader::finish() const {
  std::set<std::string, std::less<>> seen;
  for (const auto& entry : node_) {
    if (entry.first.IsSequence() || entry.first.IsMap()) {  // as<std::string> would throw
      fail_at(file_, entry.first, path_.empty() ? "(top level)" : path_, "has a key that is not plain text",
              describe_value(entry.first));
    }
    const std::string key = entry.first.as<std::string>();
    // The key's own name is the file's text: the redacted form names the map it sits in.
    const std::string unnamed = path_.empty() ? "(a top-level key)" : path_ + ".(a key)";
    if (!seen.insert(key).second) {
      fail_at(file_, entry.first, key_path(key), "appears twice in the same map", "", unnamed,
              "the key on this line appears twice in the same map");
    }
    if (!read_.contains(key)) {
      std::string known;
      for (const auto& k : read_) known += (known.empty() ? "" : ", ") + k;
      fail_at(file_, entry.first, key_path(key), "is not a known key here (known: " + known + ")", "", unnamed,
              "the key on this line is not a known key here (known: " + known + ")");
    }
  }
}

}  // namespace qarm::config

#pragma once
// Shared helpers of the configuration tests: read a shipped file, derive a bad file from it by
// replacing exactly one substring, find the line a marker sits on, and check a ConfigError.

#include <gtest/gtest.h>

#include <cstddef>
#include <fstream>
#include <functional>
#include <optional>
#include <source_location>
#include <sstream>
#include <stdexcept>
#include <string>

#include "qarm/config/config_error.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/config/scenario.hpp"
#include "test_paths.hpp"

namespace qarm::test {

/// The whole text of a file; fails the test if it cannot be read.
inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "cannot read " << path;
    throw std::runtime_error("cannot read " + path);
  }
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

/// Position of the one occurrence of `needle` in `text`; fails the test (and throws, so the
/// test stops) when `needle` is absent or appears more than once.
inline std::size_t unique_position(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  if (at == std::string::npos) {
    ADD_FAILURE() << "substring not found: '" << needle << "'";
    throw std::runtime_error("substring not found: " + needle);
  }
  if (text.find(needle, at + 1) != std::string::npos) {
    ADD_FAILURE() << "substring is not unique: '" << needle << "'";
    throw std::runtime_error("substring is not unique: " + needle);
  }
  return at;
}

/// `text` with the one occurrence of `from` replaced by `to`; a `from` that is missing (or
/// ambiguous) fails the test, so a bad-file test can never silently test the good file.
inline std::string replaced(std::string text, const std::string& from, const std::string& to) {
  text.replace(unique_position(text, from), from.size(), to);
  return text;
}

/// 1-based line of the one occurrence of `marker` in `text`.
inline int line_of(const std::string& text, const std::string& marker) {
  const std::size_t at = unique_position(text, marker);
  int line = 1;
  for (std::size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') ++line;
  }
  return line;
}

/// 1-based column of the one occurrence of `marker` in `text`.
inline int column_of(const std::string& text, const std::string& marker) {
  const std::size_t at = unique_position(text, marker);
  const std::size_t line_start = at == 0 ? std::string::npos : text.rfind('\n', at - 1);
  return static_cast<int>(line_start == std::string::npos ? at + 1 : at - line_start);
}

struct ExpectedError {
  std::string file;  ///< path of the file at fault
  std::string key;   ///< dotted key, "" for file-level errors
  std::string rule;  ///< a substring of rule()
  int line;          ///< 1-based, 0 for file-level errors
};

/// Runs `load` and checks it throws a ConfigError matching `expected`, with what() in the
/// format FILE:LINE:COL: key 'KEY': RULE. Returns the error for further checks.
inline std::optional<config::ConfigError> expect_config_error(
    const std::function<void()>& load, const ExpectedError& expected,
    std::source_location where = std::source_location::current()) {
  const ::testing::ScopedTrace trace(where.file_name(), static_cast<int>(where.line()), "expect_config_error");
  try {
    load();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.file(), expected.file);
    EXPECT_EQ(e.key(), expected.key) << e.what();
    EXPECT_NE(e.rule().find(expected.rule), std::string::npos)
        << "rule '" << e.rule() << "' does not contain '" << expected.rule << "'";
    EXPECT_EQ(e.line(), expected.line) << e.what();
    if (expected.line > 0) {
      EXPECT_GT(e.column(), 0) << e.what();
    }
    std::string prefix = e.file();
    if (e.line() > 0) {
      prefix.append(":").append(std::to_string(e.line())).append(":").append(std::to_string(e.column()));
    }
    prefix.append(": ");
    if (!e.key().empty()) prefix.append("key '").append(e.key()).append("': ");
    EXPECT_EQ(std::string(e.what()).rfind(prefix + e.rule(), 0), 0U)
        << "what() is '" << e.what() << "', expected it to start with '" << prefix << e.rule() << "'";
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw something other than ConfigError: " << e.what();
    return std::nullopt;
  }
  ADD_FAILURE() << "loaded without error; expected key '" << expected.key << "': " << expected.rule;
  return std::nullopt;
}

// ---- Per-loader shortcuts: write `text`, load it, expect the error at the line of `marker`.

inline std::string shipped_robot_path() { return source_path("config/robots/qarm.yaml"); }
inline std::string shipped_robot_text() { return read_text(shipped_robot_path()); }
inline std::string shipped_gains_path(const std::string& name) { return source_path("config/gains/" + name + ".yaml"); }
inline std::string shipped_gains_text(const std::string& name) { return read_text(shipped_gains_path(name)); }

inline std::optional<config::ConfigError> expect_robot_error(
    const std::string& text, const std::string& key, const std::string& rule, const std::string& marker,
    std::source_location where = std::source_location::current()) {
  const std::string path = write_file("robot.yaml", text);
  return expect_config_error([&] { (void)config::load_robot_model(path); }, {path, key, rule, line_of(text, marker)},
                             where);
}

inline std::optional<config::ConfigError> expect_gains_error(
    const std::string& text, const std::string& key, const std::string& rule, const std::string& marker,
    int joint_count = 4, std::source_location where = std::source_location::current()) {
  const std::string path = write_file("gains.yaml", text);
  return expect_config_error([&] { (void)config::load_gains(path, joint_count); },
                             {path, key, rule, line_of(text, marker)}, where);
}

inline std::optional<config::ConfigError> expect_scenario_error(
    const std::string& text, const std::string& key, const std::string& rule, const std::string& marker,
    std::source_location where = std::source_location::current()) {
  const std::string path = write_file("scenario.yaml", text);
  return expect_config_error([&] { (void)config::load_scenario(path); }, {path, key, rule, line_of(text, marker)},
                             where);
}

}  // namespace qarm::test

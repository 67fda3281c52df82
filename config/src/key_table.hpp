#pragma once
// A declared section of a configuration file: one row a key with its name, the member it
// fills, its type and unit, its rule and its meaning. A key's default is the member's value in
// a default-constructed struct, so it is written once, in the struct's initialiser: the reader
// falls back to it and documentation_row() shows it (docs/configuration.md is checked against
// these tables).

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "qarm/config/config_schema.hpp"
#include "qarm/controller/enum_names.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

template <class S>
struct Key {
  std::string_view name;
  std::string type;
  std::string rule;
  std::string_view meaning;
  std::function<void(MapReader&, S&)> read;
  std::function<std::string(const S&)> default_text;
};

template <class S>
using KeyTable = std::vector<Key<S>>;

namespace keys {

inline std::string number_text(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.10g", v);
  return text;
}

/// A number; `rule_text` replaces the bounds in the documentation where they say less.
template <class S>
Key<S> number(std::string_view name, double S::*member, const Rule& rule, std::string type, std::string_view meaning,
              std::string rule_text = {}) {
  std::string shown = rule_text.empty() ? rule.terse() : std::move(rule_text);
  return {name,
          std::move(type),
          std::move(shown),
          meaning,
          [name, member, rule](MapReader& m, S& s) { s.*member = m.number_or(name, s.*member, rule); },
          [member](const S& s) { return number_text(s.*member); }};
}

/// An integer of any width.
template <class S, class I>
Key<S> integer(std::string_view name, I S::*member, const Rule& rule, std::string type, std::string_view meaning,
               std::string rule_text = {}, bool hex = false) {
  std::string shown = rule_text.empty() ? rule.terse() : std::move(rule_text);
  return {name,
          std::move(type),
          std::move(shown),
          meaning,
          [name, member, rule](MapReader& m, S& s) {
            s.*member = static_cast<I>(m.integer_or(name, static_cast<std::int64_t>(s.*member), rule));
          },
          [member, hex](const S& s) {
            char text[32];
            std::snprintf(text, sizeof text, hex ? "0x%04llX" : "%lld", static_cast<long long>(s.*member));
            return std::string(text);
          }};
}

/// One number for every joint, or a list of one per joint (the caller checks the length).
template <class S>
Key<S> per_joint(std::string_view name, std::vector<double> S::*member, const Rule& rule, std::string type,
                 std::string_view meaning) {
  return {name,
          std::move(type),
          rule.terse() + "; one number, or one per joint",
          meaning,
          [name, member, rule](MapReader& m, S& s) { s.*member = m.number_or_list(name, s.*member, rule); },
          [member](const S& s) {
            std::string text;
            for (double v : s.*member) text.append(text.empty() ? "" : ", ").append(number_text(v));
            return text;
          }};
}

template <class S>
Key<S> flag(std::string_view name, bool S::*member, std::string_view meaning) {
  return {name,
          "bool",
          "",
          meaning,
          [name, member](MapReader& m, S& s) { s.*member = m.boolean_or(name, s.*member); },
          [member](const S& s) { return std::string(s.*member ? "true" : "false"); }};
}

/// A string; `shown_default` is the documentation's text for its default.
template <class S>
Key<S> text(std::string_view name, std::string S::*member, std::string type, std::string rule, std::string_view meaning,
            std::string shown_default) {
  return {name,
          std::move(type),
          std::move(rule),
          meaning,
          [name, member](MapReader& m, S& s) { s.*member = m.text_or(name, s.*member); },
          [shown_default](const S&) { return shown_default; }};
}

/// One of an enum's names.
template <class S, class E, std::size_t N>
Key<S> choice(std::string_view name, E S::*member, const controller::EnumNames<E, N>& names, std::string_view meaning,
              std::string_view note = {}) {
  std::string rule;
  for (const auto& n : names) rule.append(rule.empty() ? "`" : ", `").append(n.name).append("`");
  if (!note.empty()) rule.append("; ").append(note);
  return {name,
          "string",
          std::move(rule),
          meaning,
          [name, member, &names](MapReader& m, S& s) { s.*member = m.choice(name, names, s.*member); },
          [member, &names](const S& s) {
            return std::string("`").append(controller::name_in(names, s.*member)).append("`");
          }};
}

}  // namespace keys

/// Reads every key of `table` from `map` into `out` (absent keys keep `out`'s values).
template <class S>
void read_keys(MapReader& map, const KeyTable<S>& table, S& out) {
  for (const Key<S>& k : table) k.read(map, out);
}

/// The documentation of every key of `table`, each under `prefix` ("loop.").
template <class S>
void document_keys(const KeyTable<S>& table, std::string_view prefix, std::vector<DocumentedKey>& out) {
  const S defaults{};
  for (const Key<S>& k : table) {
    out.push_back(
        {std::string(prefix) + std::string(k.name), k.type, k.default_text(defaults), k.rule, std::string(k.meaning)});
  }
}

// Each file's declared keys, for documented_keys(): qarmd.yaml's sections (daemon_config.cpp),
// the gain files' options (gains_loader.cpp), the scenario files' (scenario.cpp).
void document_daemon_keys(std::vector<DocumentedKey>& out);
void document_gain_keys(std::vector<DocumentedKey>& out);
void document_scenario_keys(std::vector<DocumentedKey>& out);

}  // namespace qarm::config

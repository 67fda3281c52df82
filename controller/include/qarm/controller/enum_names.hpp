#pragma once
// One table of names an enum: the to_string of its values and the parse of its names (the
// configuration files' choices, the reports) both read the same array. Real-time safe.

#include <array>
#include <cstddef>
#include <optional>
#include <string_view>

namespace qarm::controller {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

template <class E, std::size_t N>
using EnumNames = std::array<EnumName<E>, N>;

/// The name of `value` in `names`; "unknown" if it has none.
template <class E, std::size_t N>
constexpr std::string_view name_in(const EnumNames<E, N>& names, E value) noexcept {
  for (const EnumName<E>& n : names) {
    if (n.value == value) return n.name;
  }
  return "unknown";
}

/// The value `name` names in `names`, if any.
template <class E, std::size_t N>
constexpr std::optional<E> value_in(const EnumNames<E, N>& names, std::string_view name) noexcept {
  for (const EnumName<E>& n : names) {
    if (n.name == name) return n.value;
  }
  return std::nullopt;
}

}  // namespace qarm::controller

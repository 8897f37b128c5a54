// Option choices as enums with their config names. An enum E gets its names by a function
//   constexpr std::array<EnumName<E>, N> EnumNames(E)
// declared next to it (found by argument-dependent lookup); the config reader and writer
// (io/config_yaml.cc) then read and write the field as one of those words, and library code
// compares enums, never strings.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>

namespace vigil {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

template <class E>
concept NamedEnum = std::is_enum_v<E> && requires(E e) {
  EnumNames(e);
};

/// The config word of `value` ("?" for a value outside the table, which a validated option never
/// holds).
template <NamedEnum E>
std::string_view ToString(E value) {
  for (const auto& entry : EnumNames(E{})) {
    if (entry.value == value) return entry.name;
  }
  return "?";
}

/// The value whose config word is `name`, or nothing.
template <NamedEnum E>
std::optional<E> EnumFromString(std::string_view name) {
  for (const auto& entry : EnumNames(E{})) {
    if (entry.name == name) return entry.value;
  }
  return std::nullopt;
}

/// "a | b | c": the words an option of type E accepts.
template <NamedEnum E>
std::string EnumChoices() {
  std::string out;
  for (const auto& entry : EnumNames(E{})) {
    if (!out.empty()) out += " | ";
    out += entry.name;
  }
  return out;
}

}  // namespace vigil

#pragma once
// How configs, files and messages spell the values of the project's enums.

#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

namespace decouple {

/// The names of an enum's values, in value order (0, 1, ...). Specialised (declared) beside each
/// enum that a config or file spells out, defined in that enum's .cpp.
template <class E>
const std::vector<const char*>& enum_names();

/// The spelling of `value`.
template <class E>
const char* enum_name(E value) {
  return enum_names<E>()[static_cast<std::size_t>(value)];
}

/// The value spelled `name`, or nullopt.
template <class E>
std::optional<E> enum_from_name(std::string_view name) {
  const std::vector<const char*>& names = enum_names<E>();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (name == names[i]) return static_cast<E>(i);
  return std::nullopt;
}

}  // namespace decouple

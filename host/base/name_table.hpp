#pragma once
// The one idiom for an enum's names: a table of (value, name) pairs that
// both parse_name and name_of read, so the two can never disagree.
#include <cstddef>
#include <string>

#include "tvray/base/error.hpp"

namespace tvray {

template <typename E>
struct NameTable {
  E value;
  const char* name;
};

// "a, b, c": the names of `table`, for messages.
template <typename E, size_t N>
std::string names_of(const NameTable<E> (&table)[N]) {
  std::string all;
  for (const auto& e : table) all += (all.empty() ? "" : ", ") + std::string(e.name);
  return all;
}

// Throws tvray::Error "WHAT: unknown name 'NAME' (a, b, c)" for a name not in `table`.
template <typename E, size_t N>
E parse_name(const NameTable<E> (&table)[N], const std::string& name, const std::string& what) {
  for (const auto& e : table)
    if (name == e.name) return e.value;
  throw Error(what + ": unknown name '" + name + "' (" + names_of(table) + ")");
}

template <typename E, size_t N>
const char* name_of(const NameTable<E> (&table)[N], E value) {
  for (const auto& e : table)
    if (e.value == value) return e.name;
  return "?";
}

}  // namespace tvray

// The names of a closed set of enum values, built from the enum's array of all
// its values and its to_string, so a new value cannot be left out of a list.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace swinglab::pipeline {

// The names of the values, in the order given.
template <typename Enum, std::size_t N, typename Name>
std::vector<std::string> names_of(const Enum (&values)[N], Name name) {
  std::vector<std::string> out;
  out.reserve(N);
  for (Enum value : values) out.emplace_back(name(value));
  return out;
}

}  // namespace swinglab::pipeline

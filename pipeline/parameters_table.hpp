// The field table of the analysis parameters (pipeline/json_fields.hpp): writes
// their JSON form and describes it. Internal to the pipeline library; the
// server reads the description as text (result_schemas_text()).
#pragma once

#include "pipeline/json_fields.hpp"
#include "pipeline/parameters.hpp"

namespace swinglab::pipeline {

const json_fields::Object<AnalysisParameters>& analysis_parameters_table();

// The names of a closed set of enum values, in the order given.
template <typename Enum, std::size_t N, typename Name>
std::vector<std::string> names_of(const Enum (&values)[N], Name name) {
  std::vector<std::string> out;
  for (Enum value : values) out.emplace_back(name(value));
  return out;
}

}  // namespace swinglab::pipeline

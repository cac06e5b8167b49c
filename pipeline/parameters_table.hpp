// The field table of the analysis parameters (pipeline/json_fields.hpp): writes
// their JSON form and describes it. Internal to the pipeline library; the
// server reads the description as text (result_schemas_text()).
#pragma once

#include "pipeline/json_fields.hpp"
#include "pipeline/parameters.hpp"

namespace swinglab::pipeline {

const json_fields::Object<AnalysisParameters>& analysis_parameters_table();

}  // namespace swinglab::pipeline

// Field tables of the result document that other documents reuse (the
// comparison's statistics), so one schema describes them everywhere. Only for
// .cpp files of libraries that link nlohmann_json (pipeline/json_fields.hpp).
#pragma once

#include "analysis/deviation.hpp"
#include "pipeline/json_fields.hpp"

namespace swinglab::pipeline {

// "DeviationStats": zero offset, relative and absolute max and RMS, count.
const json_fields::Object<analysis::DeviationStats>& deviation_stats_table();

}  // namespace swinglab::pipeline

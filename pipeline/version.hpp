// The software version (the CMake project version), written into every result
// document and the API description so a stored result says what produced it.
#pragma once

#include <string_view>

namespace swinglab::pipeline {

std::string_view software_version();

}  // namespace swinglab::pipeline

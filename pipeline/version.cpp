#include "pipeline/version.hpp"

namespace swinglab::pipeline {

std::string_view software_version() { return SWINGLAB_SOFTWARE_VERSION; }

}  // namespace swinglab::pipeline

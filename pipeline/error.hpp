// The one failure type of the pipeline's use cases. A refusal of the data by the
// analysis is not a PipelineError: it is a result (a "refused" document), stored
// like any other. The server maps the kinds to HTTP problems once
// (server/problem.cpp), the CLI to messages and exit codes once (cli/cli_support.cpp).
#pragma once

#include <string>
#include <string_view>

#include "storage/store.hpp"

namespace swinglab::pipeline {

struct PipelineError {
  enum class Kind {
    NotFound,        // the log is gone (deleted meanwhile): permanent
    InvalidPayload,  // the parameters, filter or file are malformed: permanent
    UnknownFormat,   // an export format that does not exist
    NotThreeAxis,    // a three-axis use case on a log without mz
    Refused,         // a fit refused the data (planar, thin coverage...)
    Unit,            // the log's unit cannot be converted for this format
    Busy,            // the database stayed locked: worth retrying
    Storage,         // any other storage failure (corrupt, I/O): permanent
  };
  Kind kind;
  std::string message;

  bool retryable() const { return kind == Kind::Busy; }
};

// "not_found", "invalid_payload", "unknown_format", "not_three_axis", "refused",
// "unit", "busy", "storage".
std::string_view to_string(PipelineError::Kind kind);

// NotFound and Busy keep their kind; every other storage failure is Storage,
// its message prefixed with the storage kind.
PipelineError from_storage(const storage::StorageError& error);

}  // namespace swinglab::pipeline

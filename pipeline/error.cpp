// Names of the pipeline's failure kinds and the mapping from storage failures.
#include "pipeline/error.hpp"

namespace swinglab::pipeline {

std::string_view to_string(PipelineError::Kind kind) {
  switch (kind) {
    case PipelineError::Kind::NotFound:
      return "not_found";
    case PipelineError::Kind::InvalidPayload:
      return "invalid_payload";
    case PipelineError::Kind::UnknownFormat:
      return "unknown_format";
    case PipelineError::Kind::NotThreeAxis:
      return "not_three_axis";
    case PipelineError::Kind::Refused:
      return "refused";
    case PipelineError::Kind::Unit:
      return "unit";
    case PipelineError::Kind::Busy:
      return "busy";
    case PipelineError::Kind::Storage:
      return "storage";
  }
  return "storage";
}

PipelineError from_storage(const storage::StorageError& error) {
  switch (error.kind) {
    case storage::StorageError::Kind::NotFound:
      return PipelineError{PipelineError::Kind::NotFound, error.message};
    case storage::StorageError::Kind::Busy:
      return PipelineError{PipelineError::Kind::Busy, error.message};
    default:
      return PipelineError{PipelineError::Kind::Storage,
                           std::string(storage::to_string(error.kind)) + ": " + error.message};
  }
}

}  // namespace swinglab::pipeline

#include "imucal/expected.hpp"

namespace imucal {

std::string_view to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument: return "invalid_argument";
    case ErrorCode::kIo: return "io";
    case ErrorCode::kFormat: return "format";
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kInsufficientData: return "insufficient_data";
    case ErrorCode::kNoConvergence: return "no_convergence";
    case ErrorCode::kUnsupported: return "unsupported";
  }
  return "unknown";
}

}  // namespace imucal

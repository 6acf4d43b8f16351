#pragma once
/// @file exporter.hpp
/// The exporter plugin seam: results of one input to a file format.

#include <string>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"

namespace imucal {

struct InputResult;

/// Options every exporter may look at.
struct ExportOptions {
  /// Allow projecting a calibration onto what the target format can hold (reports the error).
  bool allow_projection = false;
};

class IMUCAL_EXPORT Exporter {
 public:
  virtual ~Exporter();
  virtual std::string name() const = 0;            ///< "json", "px4", "ardupilot", ...
  virtual std::string file_extension() const = 0;  ///< ".json", ...
  /// The file's whole content, or why the result cannot be written in this format.
  virtual Expected<std::string> render(const InputResult& result, const ExportOptions& options) const = 0;
};

}  // namespace imucal

#pragma once
/// @file input.hpp
/// Reading a whole file through the registered readers (format detected from content).

#include <string>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"
#include "imucal/output_file.hpp"  // write_file_atomic
#include "imucal/reader.hpp"
#include "imucal/registry.hpp"
#include "imucal/sample_sink.hpp"

namespace imucal {

/// Reads `path` into `sink`: maps the file, detects the format from its first bytes and
/// feeds it to the matching reader. `format_hint` (a reader name) skips detection.
/// Returns the reader's name. Unrecoverable problems are errors naming the file.
IMUCAL_EXPORT Expected<std::string> read_file(const Registry& registry, const std::string& path,
                                             SampleSink& sink, const ReaderOptions& options = {},
                                             const std::string& format_hint = {});

}  // namespace imucal

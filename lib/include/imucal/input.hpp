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

/// Reads `path` into `sink`: detects the format from its first bytes and feeds the file to the
/// matching reader 8 MiB at a time (memory stays flat whatever the file's size). `format_hint` (a reader name) skips detection.
/// Returns the reader's name. Unrecoverable problems are errors naming the file.
IMUCAL_EXPORT Expected<std::string> read_file(const Registry& registry, const std::string& path,
                                             SampleSink& sink, const ReaderOptions& options = {},
                                             const std::string& format_hint = {});

/// Opens `path` for reading if it is a regular file; a FIFO, device or directory is refused
/// at once (never blocks on a FIFO with no writer). Returns the descriptor.
IMUCAL_EXPORT Expected<int> open_regular(const std::string& path);
/// The whole content of a regular file (as open_regular refuses the rest).
IMUCAL_EXPORT Expected<std::string> read_text_file(const std::string& path);

}  // namespace imucal

#pragma once
/// @file output_file.hpp
/// Writing result files safely: what a path names decides how it is written, and outputs
/// that would overwrite an input (or each other) are refused before any work is done.

#include <string>
#include <string_view>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"

namespace imucal {

/// Writes `content` to `path`:
///  - "-" is standard output;
///  - a symlink is followed to its target (also a dangling one), which is then written;
///  - a regular file, or a new one, is replaced atomically: a temporary file in the target's
///    folder, then rename (never a partial file; an existing file keeps its mode);
///  - a character device or FIFO is opened and written directly (never replaced);
///  - a directory or socket is an error.
IMUCAL_EXPORT Expected<void> write_file_atomic(const std::string& path, std::string_view content);

/// Whether write_file_atomic(path, ...) can succeed now: the target's folder takes a new file
/// (tried, then removed), or the device/FIFO is writable. The error names the path and why.
IMUCAL_EXPORT Expected<void> check_writable(const std::string& path);

/// The final target of `path` after following symlinks (the path itself when it is none).
IMUCAL_EXPORT std::string resolve_symlinks(const std::string& path);

/// A file a tool reads or writes, with the option that names it ("--json", "input").
struct NamedPath {
  std::string role;
  std::string path;
};

/// Refuses to derive further file names from `given` (`what`: "one file per sensor instance,
/// NAME.1.csv beside it") when it names an existing file that is not a regular one (/dev/null,
/// a FIFO, a directory; symlinks followed): those files would appear next to a device node.
IMUCAL_EXPORT Expected<void> check_derivable(const NamedPath& given, const std::string& what);

/// Refuses an output that is one of `inputs` or another of `outputs`: the same device and
/// inode when the file exists, else the same normalised path ("-" is stdout). Two outputs to
/// the same character device (/dev/null) are allowed. The error names both files.
IMUCAL_EXPORT Expected<void> check_distinct_outputs(const std::vector<NamedPath>& inputs,
                                                    const std::vector<NamedPath>& outputs);

}  // namespace imucal

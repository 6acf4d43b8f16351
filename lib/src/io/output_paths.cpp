// Outputs that would overwrite an input or each other are refused before any work.
#include <sys/stat.h>

#include <filesystem>
#include <optional>
#include <string>

#include "imucal/output_file.hpp"

namespace imucal {
namespace {

namespace fs = std::filesystem;

struct FileKey {
  std::string id;        // "dev:ino", "stdout" or the normalised path
  bool char_device = false;
};

FileKey key_of(const std::string& path) {
  if (path == "-") return {"stdout", false};
  const std::string target = resolve_symlinks(path);
  struct stat st {};
  if (::stat(target.c_str(), &st) == 0)
    return {std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino), S_ISCHR(st.st_mode)};
  std::error_code ec;
  const fs::path abs = fs::absolute(target, ec);
  const fs::path norm = fs::weakly_canonical(ec ? fs::path(target) : abs, ec);
  return {(ec ? abs : norm).lexically_normal().string(), false};
}

std::string describe(const NamedPath& p) { return p.role + " " + (p.path == "-" ? "- (standard output)" : p.path); }

}  // namespace

Expected<void> check_derivable(const NamedPath& given, const std::string& what) {
  if (given.path == "-") return make_error(ErrorCode::kInvalidArgument, given.role + " -: " + what + " needs a file name, not standard output");
  struct stat st {};
  if (::stat(resolve_symlinks(given.path).c_str(), &st) != 0 || S_ISREG(st.st_mode)) return {};  // new or regular
  return make_error(ErrorCode::kInvalidArgument, describe(given) + " is not a regular file (" +
                                                     (S_ISDIR(st.st_mode) ? "a directory" : S_ISCHR(st.st_mode) ? "a character device" : S_ISFIFO(st.st_mode) ? "a FIFO" : "not a plain file") +
                                                     "): " + what + "; give a regular file name");
}

Expected<void> check_distinct_outputs(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs) {
  std::vector<FileKey> in_keys, out_keys;
  for (const NamedPath& p : inputs) in_keys.push_back(key_of(p.path));
  for (const NamedPath& p : outputs) out_keys.push_back(key_of(p.path));
  for (std::size_t o = 0; o < outputs.size(); ++o) {
    for (std::size_t i = 0; i < inputs.size(); ++i)
      if (out_keys[o].id == in_keys[i].id)
        return make_error(ErrorCode::kInvalidArgument, describe(outputs[o]) + " is the same file as " + describe(inputs[i]) +
                                                           ": refusing to overwrite an input");
    for (std::size_t k = 0; k < o; ++k)
      if (out_keys[o].id == out_keys[k].id && !out_keys[o].char_device)
        return make_error(ErrorCode::kInvalidArgument, describe(outputs[k]) + " and " + describe(outputs[o]) +
                                                           " are the same file: one would overwrite the other");
  }
  return {};
}

}  // namespace imucal

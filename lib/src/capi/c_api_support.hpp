#pragma once
// Shared by the C API's files: strings the caller frees, status codes with messages, and the
// one registry of built-in plugins the C API uses.

#include <cstdlib>
#include <cstring>
#include <string>

#include "imucal/expected.hpp"
#include "imucal/registry.hpp"

namespace imucal::detail {

/// A malloc'd copy the caller releases with imucal_string_free().
inline char* c_string(const std::string& s) {
  char* p = static_cast<char*>(std::malloc(s.size() + 1));
  if (p != nullptr) std::memcpy(p, s.c_str(), s.size() + 1);
  return p;
}

/// The imucal_status of `e` (its ErrorCode + 1), with the message in *error when asked for.
inline int c_fail(const Error& e, char** error) {
  if (error != nullptr) *error = c_string(e.message);
  return static_cast<int>(e.code) + 1;
}

inline const Registry& c_registry() {
  static const Registry r = Registry::with_builtins();
  return r;
}

}  // namespace imucal::detail

#pragma once
/// @file expected.hpp
/// Error values returned instead of exceptions across the public API.

#include <cassert>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "imucal/export.hpp"

namespace imucal {

/// Broad class of a failure; the message says the rest.
enum class ErrorCode {
  kInvalidArgument,  ///< an option or a parameter makes no sense
  kIo,               ///< a file could not be opened, read or written
  kFormat,           ///< the bytes are not in the expected format
  kNotFound,         ///< a named plugin, variable or parameter does not exist
  kInsufficientData, ///< too few points, orientations or coverage for the fit asked for
  kNoConvergence,    ///< the solver did not reach a usable solution
  kUnsupported,      ///< valid input that imucal cannot handle (yet)
};

/// What a failure hinges on, where a caller acts on it rather than only showing the message.
enum class ErrorCause {
  kUnspecified,
  kRankDeficient,  ///< the data cannot determine every parameter (kInsufficientData)
};

/// "invalid_argument", "io", ... (stable names for JSON and logs).
IMUCAL_EXPORT std::string_view to_string(ErrorCode code);

/// A failure: its class and a message meant for the user (file, position, reason, what to do).
struct Error {
  ErrorCode code = ErrorCode::kInvalidArgument;
  std::string message;
  ErrorCause cause = ErrorCause::kUnspecified;  ///< for callers that act on it; JSON and the C API carry code and message
};

/// Either a value or an Error (a small stand-in for C++23 std::expected).
template <class T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}          // NOLINT: implicit by design
  Expected(Error error) : v_(std::move(error)) {}      // NOLINT: implicit by design
  bool has_value() const { return v_.index() == 0; }
  explicit operator bool() const { return has_value(); }
  T& value() & { assert(has_value()); return std::get<0>(v_); }
  const T& value() const& { assert(has_value()); return std::get<0>(v_); }
  T&& value() && { assert(has_value()); return std::get<0>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { assert(!has_value()); return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

/// Expected<void>: success or an Error.
template <>
class Expected<void> {
 public:
  Expected() = default;
  Expected(Error error) : error_(std::move(error)), ok_(false) {}  // NOLINT
  bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const { assert(!ok_); return error_; }

 private:
  Error error_;
  bool ok_ = true;
};

/// Shorthand to build an Error.
inline Error make_error(ErrorCode code, std::string message, ErrorCause cause = ErrorCause::kUnspecified) {
  return Error{code, std::move(message), cause};
}

}  // namespace imucal

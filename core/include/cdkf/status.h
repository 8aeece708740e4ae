// Status and Result<T>: the error values returned at every boundary of CDKF-Track.
//
// A Status is either OK or carries a code and a human-readable message that names the offending
// file, line, field or key. Result<T> holds either a T or a non-OK Status. Both are plain values
// (copyable, movable) and thread-compatible: distinct objects may be used from distinct threads.
// Modelled on LevelDB's include/leveldb/status.h. Both are [[nodiscard]]: a call whose Status
// or Result is dropped does not compile without a warning.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace cdkf {

class [[nodiscard]] Status {
 public:
  enum class Code { kOk = 0, kInvalidArgument, kNotFound, kIoError, kCorruption, kInternal };

  Status() = default;  // OK

  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string msg) {
    return Status(Code::kInvalidArgument, std::move(msg));
  }
  static Status NotFound(std::string msg) { return Status(Code::kNotFound, std::move(msg)); }
  static Status IoError(std::string msg) { return Status(Code::kIoError, std::move(msg)); }
  static Status Corruption(std::string msg) { return Status(Code::kCorruption, std::move(msg)); }
  static Status Internal(std::string msg) { return Status(Code::kInternal, std::move(msg)); }

  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  const std::string& message() const { return message_; }
  // "OK" or "<code name>: <message>".
  std::string ToString() const;

  // Returns a copy whose message is "<prefix>: <message>" (no-op for OK).
  Status WithPrefix(const std::string& prefix) const;

 private:
  Status(Code code, std::string msg) : code_(code), message_(std::move(msg)) {}

  Code code_ = Code::kOk;
  std::string message_;
};

// Holds a value or a non-OK Status.
// REQUIRES: the Status passed to the error constructor is not OK.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}          // NOLINT(google-explicit-constructor)
  Result(Status status) : status_(std::move(status)) {}  // NOLINT(google-explicit-constructor)

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  // REQUIRES: ok().
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace cdkf

// Returns early from the enclosing function when `expr` yields a non-OK Status.
#define CDKF_RETURN_IF_ERROR(expr)               \
  do {                                           \
    ::cdkf::Status cdkf_status_ = (expr);        \
    if (!cdkf_status_.ok()) return cdkf_status_; \
  } while (0)

// `CDKF_ASSIGN_OR_RETURN(auto rows, ReadRows(path));` evaluates the Result<T> expression once;
// on error returns its Status from the enclosing function (which returns Status or Result<U>),
// else declares or assigns `lhs` from the moved value.
#define CDKF_ASSIGN_OR_RETURN(lhs, expr) \
  CDKF_ASSIGN_OR_RETURN_IMPL_(CDKF_STATUS_CONCAT_(cdkf_result_, __LINE__), lhs, expr)
#define CDKF_ASSIGN_OR_RETURN_IMPL_(result, lhs, expr) \
  auto result = (expr);                                \
  if (!result.ok()) return result.status();            \
  lhs = std::move(result).value()
#define CDKF_STATUS_CONCAT_(a, b) CDKF_STATUS_CONCAT_INNER_(a, b)
#define CDKF_STATUS_CONCAT_INNER_(a, b) a##b

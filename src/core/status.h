// Status and Result<T>: the error values that cross every library boundary.
//
// Thread safety: Status and Result are plain values; distinct objects may be used from
// different threads, a shared one only for reading.
//
// Codes carry the canonical gRPC/absl numbers, so the service edge converts them with one
// cast (see server/rpc). An OK status holds no message and costs one int.
//
// An INVALID_ARGUMENT may carry its field violations as data (violations(): field path +
// description, as google.rpc.BadRequest's FieldViolation), so that the layers above (the rpc
// status details, the CLI, the Python client) never parse the message; the message stays the
// human text, the violations as "field: description" joined by "; ".
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace triax {

// Canonical status codes, numbered as in google.rpc.Code.
enum class StatusCode : int {
  kOk = 0,
  kCancelled = 1,
  kUnknown = 2,
  kInvalidArgument = 3,
  kDeadlineExceeded = 4,
  kNotFound = 5,
  kAlreadyExists = 6,
  kPermissionDenied = 7,
  kResourceExhausted = 8,
  kFailedPrecondition = 9,
  kAborted = 10,
  kOutOfRange = 11,
  kUnimplemented = 12,
  kInternal = 13,
  kUnavailable = 14,
  kDataLoss = 15,
  kUnauthenticated = 16,
};

// Name of a code, e.g. "INVALID_ARGUMENT".
const char* StatusCodeName(StatusCode code);

// One bad field of a request: its proto path ("shear.stop_strain", "size.sizes[1]",
// "axes[0].values[2]") and what is wrong with it ("-5 is outside (0, 1e+08]").
struct FieldViolation {
  std::string field;
  std::string description;
  bool operator==(const FieldViolation&) const = default;
};

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  // INVALID_ARGUMENT naming no field (or one only in its text).
  static Status InvalidArgument(std::string m) {
    return {StatusCode::kInvalidArgument, std::move(m)};
  }
  // INVALID_ARGUMENT naming one field: message "field: description", one violation.
  static Status InvalidField(std::string field, std::string description);
  // INVALID_ARGUMENT naming every field in `v` (REQUIRES: non-empty): message the
  // "field: description"s joined by "; ".
  static Status InvalidFields(std::vector<FieldViolation> v);
  static Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
  static Status FailedPrecondition(std::string m) {
    return {StatusCode::kFailedPrecondition, std::move(m)};
  }
  static Status OutOfRange(std::string m) { return {StatusCode::kOutOfRange, std::move(m)}; }
  static Status ResourceExhausted(std::string m) {
    return {StatusCode::kResourceExhausted, std::move(m)};
  }
  static Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
  static Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
  static Status Unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
  static Status Cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }
  static Status Aborted(std::string m) { return {StatusCode::kAborted, std::move(m)}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // The fields this status names as data; empty for most statuses.
  const std::vector<FieldViolation>& violations() const;
  // The same status in a context: message "context: message", each violation's description
  // followed by " (context)".
  Status WithContext(const std::string& context) const;
  // "OK" or "CODE_NAME: message".
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
  std::shared_ptr<const std::vector<FieldViolation>> violations_;  // null: none
};

// Either a value or a non-OK Status.
// REQUIRES: value() only when ok(); status() is OK when a value is held.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : v_(std::move(status)) {}  // NOLINT; REQUIRES: !status.ok()

  bool ok() const { return std::holds_alternative<T>(v_); }
  Status status() const { return ok() ? Status() : std::get<Status>(v_); }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace triax

#define TRIAX_RETURN_IF_ERROR(expr)                \
  do {                                             \
    ::triax::Status triax_status_ = (expr);        \
    if (!triax_status_.ok()) return triax_status_; \
  } while (0)

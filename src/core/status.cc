#include "core/status.h"

namespace triax {

const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "OK";
    case StatusCode::kCancelled:
      return "CANCELLED";
    case StatusCode::kUnknown:
      return "UNKNOWN";
    case StatusCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case StatusCode::kDeadlineExceeded:
      return "DEADLINE_EXCEEDED";
    case StatusCode::kNotFound:
      return "NOT_FOUND";
    case StatusCode::kAlreadyExists:
      return "ALREADY_EXISTS";
    case StatusCode::kPermissionDenied:
      return "PERMISSION_DENIED";
    case StatusCode::kResourceExhausted:
      return "RESOURCE_EXHAUSTED";
    case StatusCode::kFailedPrecondition:
      return "FAILED_PRECONDITION";
    case StatusCode::kAborted:
      return "ABORTED";
    case StatusCode::kOutOfRange:
      return "OUT_OF_RANGE";
    case StatusCode::kUnimplemented:
      return "UNIMPLEMENTED";
    case StatusCode::kInternal:
      return "INTERNAL";
    case StatusCode::kUnavailable:
      return "UNAVAILABLE";
    case StatusCode::kDataLoss:
      return "DATA_LOSS";
    case StatusCode::kUnauthenticated:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

Status Status::InvalidField(std::string field, std::string description) {
  return InvalidFields({FieldViolation{std::move(field), std::move(description)}});
}

Status Status::InvalidFields(std::vector<FieldViolation> v) {
  std::string m;
  for (const FieldViolation& f : v) {
    if (!m.empty()) m += "; ";
    m += f.field + ": " + f.description;
  }
  Status s(StatusCode::kInvalidArgument, std::move(m));
  if (!v.empty()) s.violations_ = std::make_shared<const std::vector<FieldViolation>>(std::move(v));
  return s;
}

const std::vector<FieldViolation>& Status::violations() const {
  static const std::vector<FieldViolation> kNone;
  return violations_ ? *violations_ : kNone;
}

Status Status::WithContext(const std::string& context) const {
  Status s(code_, context + ": " + message_);
  if (violations_) {
    std::vector<FieldViolation> v = *violations_;
    for (FieldViolation& f : v) f.description += " (" + context + ")";
    s.violations_ = std::make_shared<const std::vector<FieldViolation>>(std::move(v));
  }
  return s;
}

std::string Status::ToString() const {
  if (ok()) return "OK";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

}  // namespace triax

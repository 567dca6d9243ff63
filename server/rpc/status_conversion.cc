#include "server/rpc/status_conversion.h"

#include <spdlog/spdlog.h>

#include "google/rpc/error_details.pb.h"
#include "google/rpc/status.pb.h"

namespace triax::server {

grpc::Status ToGrpcStatus(const Status& s) {
  if (s.ok()) return grpc::Status::OK;
  constexpr size_t kMaxMessage = 1024;
  std::string msg = s.message().substr(0, kMaxMessage);
  grpc::StatusCode code;
  switch (s.code()) {
    case StatusCode::kCancelled:
      code = grpc::StatusCode::CANCELLED;
      break;
    case StatusCode::kInvalidArgument:
      code = grpc::StatusCode::INVALID_ARGUMENT;
      break;
    case StatusCode::kDeadlineExceeded:
      code = grpc::StatusCode::DEADLINE_EXCEEDED;
      break;
    case StatusCode::kNotFound:
      code = grpc::StatusCode::NOT_FOUND;
      break;
    case StatusCode::kAlreadyExists:
      code = grpc::StatusCode::ALREADY_EXISTS;
      break;
    case StatusCode::kPermissionDenied:
      code = grpc::StatusCode::PERMISSION_DENIED;
      break;
    case StatusCode::kResourceExhausted:
      code = grpc::StatusCode::RESOURCE_EXHAUSTED;
      break;
    case StatusCode::kFailedPrecondition:
      code = grpc::StatusCode::FAILED_PRECONDITION;
      break;
    case StatusCode::kAborted:
      code = grpc::StatusCode::ABORTED;
      break;
    case StatusCode::kOutOfRange:
      code = grpc::StatusCode::OUT_OF_RANGE;
      break;
    case StatusCode::kUnimplemented:
      code = grpc::StatusCode::UNIMPLEMENTED;
      break;
    case StatusCode::kUnavailable:
      code = grpc::StatusCode::UNAVAILABLE;
      break;
    case StatusCode::kDataLoss:
      code = grpc::StatusCode::DATA_LOSS;
      break;
    case StatusCode::kUnauthenticated:
      code = grpc::StatusCode::UNAUTHENTICATED;
      break;
    case StatusCode::kInternal:
      spdlog::error("internal error returned to a client: {}", s.message());
      code = grpc::StatusCode::INTERNAL;
      msg = "internal error (see the daemon log)";
      break;
    default:
      code = grpc::StatusCode::UNKNOWN;
      break;
  }
  if (s.violations().empty()) return grpc::Status(code, msg);
  // The field violations as data: a google.rpc.Status holding one google.rpc.BadRequest, in
  // the status details (the grpc-status-details-bin trailer), each field and description cut
  // as the message is.
  google::rpc::BadRequest bad;
  for (const FieldViolation& v : s.violations()) {
    auto* f = bad.add_field_violations();
    f->set_field(v.field.substr(0, kMaxMessage));
    f->set_description(v.description.substr(0, kMaxMessage));
  }
  google::rpc::Status details;
  details.set_code(static_cast<int>(code));
  details.set_message(msg);
  details.add_details()->PackFrom(bad);
  return grpc::Status(code, msg, details.SerializeAsString());
}

std::vector<FieldViolation> FieldViolationsOf(const grpc::Status& s) {
  std::vector<FieldViolation> out;
  if (s.error_details().empty()) return out;
  google::rpc::Status details;
  if (!details.ParseFromString(s.error_details())) return out;
  for (const auto& any : details.details()) {
    google::rpc::BadRequest bad;
    if (!any.Is<google::rpc::BadRequest>() || !any.UnpackTo(&bad)) continue;
    for (const auto& f : bad.field_violations()) out.push_back({f.field(), f.description()});
  }
  return out;
}

}  // namespace triax::server

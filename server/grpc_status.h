// The one place that turns domain statuses into gRPC statuses (ferret/v1/service.proto,
// "Errors"). Domain code returns absl::Status with the absl code of the situation; handlers
// call ToGrpcStatus() on the way out and never pick codes themselves.
#pragma once

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace ferret::server {

// Same code, same message. absl and gRPC share the google.rpc.Code numbering, so the mapping is
// by value (absl::Status already turns an out-of-range code into UNKNOWN).
grpc::Status ToGrpcStatus(const absl::Status& status);

// The numeric code for StepError.code on the Connect stream (google.rpc.Code).
int ToStepErrorCode(const absl::Status& status);

}  // namespace ferret::server

#include "server/grpc_status.h"

#include <string>

namespace ferret::server {

int ToStepErrorCode(const absl::Status& status) { return static_cast<int>(status.code()); }

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(ToStepErrorCode(status)),
                      std::string(status.message()));
}

}  // namespace ferret::server

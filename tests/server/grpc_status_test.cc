#include "server/grpc_status.h"

#include <gtest/gtest.h>

namespace ferret::server {
namespace {

TEST(GrpcStatusTest, CodesAndMessagesCarryOver) {
  const struct {
    absl::Status in;
    grpc::StatusCode out;
  } cases[] = {
      {absl::InvalidArgumentError("bad pose"), grpc::INVALID_ARGUMENT},
      {absl::NotFoundError("no session"), grpc::NOT_FOUND},
      {absl::FailedPreconditionError("paused"), grpc::FAILED_PRECONDITION},
      {absl::ResourceExhaustedError("sessions"), grpc::RESOURCE_EXHAUSTED},
      {absl::AlreadyExistsError("request id"), grpc::ALREADY_EXISTS},
      {absl::AbortedError("sequence"), grpc::ABORTED},
      {absl::UnavailableError("restoring"), grpc::UNAVAILABLE},
      {absl::PermissionDeniedError("not yours"), grpc::PERMISSION_DENIED},
      {absl::UnauthenticatedError("token"), grpc::UNAUTHENTICATED},
      {absl::DeadlineExceededError("late"), grpc::DEADLINE_EXCEEDED},
  };
  for (const auto& c : cases) {
    const grpc::Status s = ToGrpcStatus(c.in);
    EXPECT_EQ(s.error_code(), c.out) << c.in;
    EXPECT_EQ(s.error_message(), std::string(c.in.message()));
  }
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
}

}  // namespace
}  // namespace ferret::server

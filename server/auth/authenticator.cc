#include "server/auth/authenticator.h"

#include <fmt/format.h>

namespace ferret::server {

absl::StatusOr<Principal> Authenticator::Authenticate(std::string_view authorization) const {
  if (!enabled()) return Principal{};
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return absl::UnauthenticatedError("this server needs 'authorization: Bearer <token>'");
  }
  if (authorization.substr(0, kBearer.size()) != kBearer) {
    return absl::UnauthenticatedError("the authorization metadata must be 'Bearer <token>'");
  }
  auto it = tokens_.find(authorization.substr(kBearer.size()));
  if (it == tokens_.end()) return absl::UnauthenticatedError("unknown token");
  return Principal{it->second.name, it->second.role};
}

absl::Status Authenticator::CheckAccess(const Principal& who, const std::string& owner) {
  if (who.role == Role::kOperator || who.name == owner) return absl::OkStatus();
  return absl::PermissionDeniedError(
      fmt::format("'{}' may only touch the sessions it created", who.name));
}

}  // namespace ferret::server

// Authenticator: bearer tokens -> principals. Operator tokens may see and control every
// session; robot tokens only the sessions they created. With no tokens configured, auth is off
// and every caller is the anonymous operator (the server then listens on loopback only unless
// told otherwise; see ServerOptions).
//
// Thread-safety: immutable after construction.
#pragma once

#include <map>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace ferret::server {

enum class Role { kOperator, kRobot };

struct Principal {
  std::string name;  // "" when auth is off
  Role role = Role::kOperator;
};

struct TokenEntry {
  std::string name;  // the principal, e.g. "robot-7" or "alice"
  Role role = Role::kRobot;
};

class Authenticator {
 public:
  Authenticator() = default;
  // token -> who. Empty: auth off.
  explicit Authenticator(const std::map<std::string, TokenEntry>& tokens)
      : tokens_(tokens.begin(), tokens.end()) {}

  bool enabled() const { return !tokens_.empty(); }
  // `authorization` is the metadata value ("Bearer <token>"), empty when absent.
  // UNAUTHENTICATED when auth is on and it is missing, malformed or unknown.
  absl::StatusOr<Principal> Authenticate(std::string_view authorization) const;
  // PERMISSION_DENIED unless `who` may touch a session owned by `owner`.
  static absl::Status CheckAccess(const Principal& who, const std::string& owner);

 private:
  std::map<std::string, TokenEntry, std::less<>> tokens_;
};

}  // namespace ferret::server

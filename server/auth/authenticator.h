// Authenticator: bearer tokens -> principals. Operator tokens may see and control every
// session; robot tokens only the sessions they created. With no tokens configured, auth is off
// and every caller is the anonymous operator (the server then listens on loopback only unless
// told otherwise; see ServerOptions).
//
// Tokens are kept as SHA-256 digests and a presented token is compared with every one of
// them in constant time, so that neither the stored tokens nor the time an answer takes tell
// how much of a guess was right.
//
// Thread-safety: immutable after construction, but for the failure log (FailureLog), which
// is safe to call concurrently.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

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
  explicit Authenticator(const std::map<std::string, TokenEntry>& tokens);

  bool enabled() const { return !tokens_.empty(); }
  // `authorization` is the metadata value ("Bearer <token>"), empty when absent.
  // UNAUTHENTICATED when auth is on and it is missing, malformed or unknown.
  absl::StatusOr<Principal> Authenticate(std::string_view authorization) const;
  // PERMISSION_DENIED unless `who` may touch a session owned by `owner`.
  static absl::Status CheckAccess(const Principal& who, std::string_view owner);

  // Whether a failed authentication is logged now: the first in each second is, with the
  // number left unlogged since the last one in `*suppressed`.
  bool ShouldLogFailure(std::uint64_t* suppressed) const;

 private:
  using Digest = std::array<unsigned char, 32>;
  std::vector<std::pair<Digest, TokenEntry>> tokens_;
  mutable std::atomic<std::int64_t> last_failure_log_ms_{-1'000'000};
  mutable std::atomic<std::uint64_t> unlogged_failures_{0};
};

}  // namespace ferret::server

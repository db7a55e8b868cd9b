#include "server/auth/authenticator.h"

#include <openssl/crypto.h>
#include <openssl/sha.h>

#include <fmt/format.h>

namespace ferret::server {
namespace {

std::array<unsigned char, 32> Sha256(std::string_view text) {
  std::array<unsigned char, 32> digest{};
  SHA256(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest.data());
  return digest;
}

}  // namespace

Authenticator::Authenticator(const std::map<std::string, TokenEntry>& tokens) {
  tokens_.reserve(tokens.size());
  for (const auto& [token, entry] : tokens) tokens_.emplace_back(Sha256(token), entry);
}

absl::StatusOr<Principal> Authenticator::Authenticate(std::string_view authorization) const {
  if (!enabled()) return Principal{};
  constexpr std::string_view kBearer = "Bearer ";
  if (authorization.empty()) {
    return absl::UnauthenticatedError("this server needs 'authorization: Bearer <token>'");
  }
  if (authorization.substr(0, kBearer.size()) != kBearer) {
    return absl::UnauthenticatedError("the authorization metadata must be 'Bearer <token>'");
  }
  const Digest presented = Sha256(authorization.substr(kBearer.size()));
  // Every entry compared, none skipped: the time does not depend on which one matches.
  const TokenEntry* match = nullptr;
  for (const auto& [digest, entry] : tokens_) {
    const bool equal = CRYPTO_memcmp(digest.data(), presented.data(), digest.size()) == 0;
    if (equal) match = &entry;
  }
  if (match == nullptr) return absl::UnauthenticatedError("unknown token");
  return Principal{match->name, match->role};
}

bool Authenticator::ShouldLogFailure(std::uint64_t* suppressed) const {
  const std::int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::steady_clock::now().time_since_epoch())
                               .count();
  std::int64_t last = last_failure_log_ms_.load();
  if (now - last < 1000 || !last_failure_log_ms_.compare_exchange_strong(last, now)) {
    unlogged_failures_.fetch_add(1);
    return false;
  }
  *suppressed = unlogged_failures_.exchange(0);
  return true;
}

absl::Status Authenticator::CheckAccess(const Principal& who, std::string_view owner) {
  if (who.role == Role::kOperator || who.name == owner) return absl::OkStatus();
  return absl::PermissionDeniedError(
      fmt::format("'{}' may only touch the sessions it created", who.name));
}

}  // namespace ferret::server

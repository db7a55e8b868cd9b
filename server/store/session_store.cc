#include "server/store/session_store.h"

namespace ferret::server {

absl::StatusOr<StoredSession> SessionStore::LoadSession(const std::string& id) {
  auto rows = LoadSessions();
  if (!rows.ok()) return rows.status();
  for (StoredSession& row : *rows) {
    if (row.id == id) return std::move(row);
  }
  return absl::NotFoundError("no session '" + id.substr(0, 64) + "'");
}

absl::StatusOr<std::optional<StoredSession>> SessionStore::FindRequest(
    const std::string& owner, const std::string& request_id) {
  auto rows = LoadSessions();
  if (!rows.ok()) return rows.status();
  for (StoredSession& row : *rows) {
    if (row.owner == owner && row.request_id == request_id) return std::move(row);
  }
  return std::nullopt;
}

}  // namespace ferret::server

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

}  // namespace ferret::server

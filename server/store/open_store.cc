#include "server/store/open_store.h"

#include "server/store/postgres_session_store.h"
#include "server/store/sqlite_session_store.h"

namespace ferret::server {

bool IsPostgresStore(const std::string& store) {
  return store.rfind("postgresql://", 0) == 0 || store.rfind("postgres://", 0) == 0;
}

std::string RedactedStore(const std::string& store) {
  if (!IsPostgresStore(store)) return store;
  // scheme://user:password@host...: the password is between the first ':' after the scheme's
  // "//" and the '@' that ends the user part.
  const std::size_t start = store.find("//") + 2;
  const std::size_t at = store.find('@', start);
  if (at == std::string::npos) return store;
  const std::size_t colon = store.find(':', start);
  if (colon == std::string::npos || colon > at) return store;
  return store.substr(0, colon + 1) + "***" + store.substr(at);
}

absl::StatusOr<std::unique_ptr<SessionStore>> OpenSessionStore(const std::string& store,
                                                               const PostgresReplica& replica) {
  if (IsPostgresStore(store)) {
    auto pg = PostgresSessionStore::Open(store, 4, replica);
    if (!pg.ok()) return pg.status();
    return std::unique_ptr<SessionStore>(*std::move(pg));
  }
  auto sqlite = SqliteSessionStore::Open(store);
  if (!sqlite.ok()) return sqlite.status();
  return std::unique_ptr<SessionStore>(*std::move(sqlite));
}

}  // namespace ferret::server

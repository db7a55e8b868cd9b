// The session store a --store value names: a PostgreSQL connection URI (postgresql://... or
// postgres://...) opens PostgresSessionStore, anything else is the path of a SQLite file.
#pragma once

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "server/store/postgres_session_store.h"
#include "server/store/session_store.h"

namespace ferret::server {

bool IsPostgresStore(const std::string& store);
// `store` as logs and metrics may show it: a URI's password replaced by "***".
std::string RedactedStore(const std::string& store);

// `replica`: for a PostgreSQL store shared by replicas (ignored for SQLite, which
// ServerOptions::Validate refuses with a replica id).
absl::StatusOr<std::unique_ptr<SessionStore>> OpenSessionStore(const std::string& store,
                                                               const PostgresReplica& replica = {});

}  // namespace ferret::server

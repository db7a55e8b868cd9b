// PostgresSessionStore: the SessionStore on a PostgreSQL server (15, through libpqxx), for a
// store that outlives the machine ferretd runs on. The same tables and contract as
// SqliteSessionStore (session_store.h): each call is one transaction, committed (and so
// durable: synchronous_commit is the server's, on by default) before it returns; a failed
// call changed nothing and is UNAVAILABLE with the server's message, so a step answers
// "nothing changed, resend it" as with SQLite.
//
// Connections: a pool of `connections` (each used by one call at a time; a call waits for a
// free one); a connection found broken is opened again by the next call that takes it.
//
// One ferretd at a time, as with SQLite: Open takes a session-level advisory lock (key
// kAdvisoryLock) on a connection of its own, held while the store is open, and refuses a
// store another process holds with FAILED_PRECONDITION. Every writing transaction first checks
// that this connection's backend still holds the lock; once it is gone (the server restarted,
// the connection was cut) every write is refused (UNAVAILABLE) rather than risk two writers,
// until ferretd is restarted. Several replicas sharing one store, each holding its own
// sessions with leases and fencing, is not built yet.
//
// Thread-safety: all methods may be called from several threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "server/store/session_store.h"

namespace ferret::server {

class PostgresSessionStore final : public SessionStore {
 public:
  static constexpr std::int64_t kAdvisoryLock = 0x6665727265746462;  // "ferretdb"

  // `url`: a libpq connection string or URI (postgresql://user@host:port/db). Creates the
  // schema when missing. UNAVAILABLE when the server cannot be reached; FAILED_PRECONDITION
  // when another ferretd holds the store.
  static absl::StatusOr<std::unique_ptr<PostgresSessionStore>> Open(const std::string& url,
                                                                    int connections = 4);
  ~PostgresSessionStore() override;
  PostgresSessionStore(const PostgresSessionStore&) = delete;
  PostgresSessionStore& operator=(const PostgresSessionStore&) = delete;

  absl::Status CreateSession(const StoredSession& session) override;
  absl::Status CommitStep(const StoredSession& session, const StoredStep& step,
                          std::optional<std::string_view> snapshot) override;
  absl::Status SaveFrame(const std::string& id, std::uint64_t sequence,
                         std::string_view frame) override;
  absl::Status SaveSnapshot(const std::string& id, std::uint64_t sequence,
                            std::string_view snapshot) override;
  absl::Status UpdateSession(const StoredSession& session) override;
  absl::StatusOr<std::vector<StoredSession>> LoadSessions() override;
  absl::StatusOr<std::optional<StoredSnapshot>> LoadSnapshot(const std::string& id) override;
  absl::StatusOr<std::vector<StoredStep>> LoadStepsAfter(const std::string& id,
                                                         std::uint64_t sequence) override;
  absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) override;
  absl::Status DropSnapshot(const std::string& id) override;

 private:
  class Pool;
  explicit PostgresSessionStore(std::unique_ptr<Pool> pool);

  std::unique_ptr<Pool> pool_;  // with the connection that holds kAdvisoryLock
};

}  // namespace ferret::server

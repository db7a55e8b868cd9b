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
// One ferretd at a time by default, as with SQLite: Open takes a session-level advisory lock
// (key kAdvisoryLock) on a connection of its own, held while the store is open, and refuses a
// store another process holds with FAILED_PRECONDITION. Every writing transaction first checks
// that this connection's backend still holds the lock; once it is gone (the server restarted,
// the connection was cut) every write is refused (UNAVAILABLE) rather than risk two writers,
// until ferretd is restarted.
//
// Replicas (PostgresReplica::id set): several ferretd share the store, each session held by
// one of them. A session's row names its holder, an epoch and a lease (database time, so the
// replicas' clocks do not matter). CreateSession holds the new session; Acquire takes one
// over when it has no holder, its lease ran out, or its holder is gone: every replica holds an
// advisory lock keyed by its id on its own connection while it runs, so a killed replica's
// sessions are free at once, a paused one's when its lease runs out. Every write of a session
// locks its row and checks holder and epoch in the same transaction, so a replica that lost a
// session (paused past its lease, cut off) can never commit for it again: the write is
// UNAVAILABLE and the session is no longer held. A thread renews, every third of
// `lease_seconds`, the leases of the held sessions used (looked up or written) within a lease;
// one that finds a session taken over drops it from the held ones. A session whose calls went
// to another replica (the proxy's hash moved, e.g. when a replica came back) is not renewed,
// so that replica takes it over once the lease ends; an expired lease alone takes nothing
// away (the epoch decides).
//
// Thread-safety: all methods may be called from several threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "server/store/held_sessions.h"
#include "server/store/session_store.h"

namespace pqxx {
class transaction_base;
}  // namespace pqxx

namespace ferret::server {

struct PostgresReplica {
  std::string id;              // "": one ferretd holds the whole store
  double lease_seconds = 5.0;  // how long a paused replica keeps its sessions, in (0, 3600]

  absl::Status Validate() const;
};

class PostgresSessionStore final : public SessionStore {
 public:
  static constexpr std::int64_t kAdvisoryLock = 0x6665727265746462;  // "ferretdb"

  // `url`: a libpq connection string or URI (postgresql://user@host:port/db). Creates the
  // schema when missing (and adds the replica columns to an older one). UNAVAILABLE when the
  // server cannot be reached; FAILED_PRECONDITION when another ferretd holds the store, or
  // runs as the same replica.
  static absl::StatusOr<std::unique_ptr<PostgresSessionStore>> Open(const std::string& url,
                                                                    int connections = 4,
                                                                    PostgresReplica replica = {});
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
  absl::StatusOr<StoredSession> LoadSession(const std::string& id) override;
  absl::StatusOr<std::optional<StoredSession>> FindRequest(const std::string& owner,
                                                           const std::string& request_id) override;
  absl::StatusOr<std::optional<StoredSnapshot>> LoadSnapshot(const std::string& id) override;
  absl::StatusOr<std::vector<StoredStep>> LoadStepsAfter(const std::string& id,
                                                         std::uint64_t sequence) override;
  absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) override;
  absl::Status DropSnapshot(const std::string& id) override;

  bool shared() const override { return !replica_.id.empty(); }
  absl::StatusOr<StoredSession> Acquire(const std::string& id) override;
  bool Holds(const std::string& id) const override;
  void Release(const std::string& id) override;

  // The advisory lock key of replica `id` (a 64-bit hash of it).
  static std::int64_t ReplicaLockKey(const std::string& id);

 private:
  class Pool;
  PostgresSessionStore(std::unique_ptr<Pool> pool, PostgresReplica replica);

  // Inside a writing transaction of session `id`: the global lock is still ours, or (replicas)
  // the row is locked and still ours at our epoch; throws otherwise (the call is UNAVAILABLE).
  void Fence(pqxx::transaction_base& w, const std::string& id);
  // Renews the leases held (HeldSessions' thread).
  void Renew();

  const PostgresReplica replica_;
  std::unique_ptr<Pool> pool_;            // with the connection that holds kAdvisoryLock or ours
  std::unique_ptr<HeldSessions> leases_;  // replicas only: the held sessions and their renewal
};

}  // namespace ferret::server

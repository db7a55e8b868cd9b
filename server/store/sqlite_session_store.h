// SqliteSessionStore: the embedded SessionStore, one SQLite file in WAL mode with
// synchronous=FULL, so that a step the server acknowledged survives a power cut. One
// connection for everything, guarded by a mutex (SQLite serialises writers anyway), and a
// second one that only checkpoints the WAL into the database file, from Maintain() (called off
// the answer's path), so that step commits do not pay for it. A commit still checkpoints when
// the WAL has grown past 16x that threshold (nobody calls Maintain). A background snapshot is
// written in parts of 256 KiB, each its own transaction, and what it covers is deleted a row
// at a time: with one writer, a step's commit waits for one part, not for the megabytes of a
// sensor session's snapshot. The store is held by one process at a time (store_lock.h).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "server/store/session_store.h"
#include "server/store/store_lock.h"

struct sqlite3;

namespace ferret::server {

class SqliteSessionStore final : public SessionStore {
 public:
  // Opens (creating when missing) the file at `path` and its schema. UNAVAILABLE with SQLite's
  // message when the file cannot be opened or is not a ferret store; FAILED_PRECONDITION when
  // another process holds it (StoreLock).
  static absl::StatusOr<std::unique_ptr<SqliteSessionStore>> Open(const std::string& path);
  ~SqliteSessionStore() override;
  SqliteSessionStore(const SqliteSessionStore&) = delete;
  SqliteSessionStore& operator=(const SqliteSessionStore&) = delete;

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
  // A passive WAL checkpoint once the WAL holds 1000 pages (SQLite's own threshold).
  void Maintain() override;

 private:
  SqliteSessionStore(StoreLock lock, sqlite3* db) : lock_(std::move(lock)), db_(db) {}
  absl::Status Exec(const char* sql) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // `body` in one IMMEDIATE transaction: committed when it returns OK, rolled back otherwise
  // (and when the COMMIT fails).
  absl::Status InTransaction(const std::function<absl::Status()>& body)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status WriteSession(const StoredSession& s, bool insert) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A snapshot stored whole inside the caller's transaction (a step committed with it), with
  // what it covers deleted.
  absl::Status WriteSnapshot(const std::string& id, std::uint64_t sequence,
                             std::string_view snapshot) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The snapshots row made to name a snapshot (`bytes`, or its `parts` in snapshot_parts)
  // unless it names a newer one, and the redo records it covers cleared.
  absl::Status PointSnapshot(const std::string& id, std::uint64_t sequence, std::string_view bytes,
                             std::size_t parts) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Deletes from `table`, one transaction each, the rows `select_one` (a SELECT of one rowid,
  // session id bound as ?1) picks until it picks none.
  absl::Status DeleteEach(const std::string& id, const char* select_one, const char* table)
      ABSL_LOCKS_EXCLUDED(mu_);
  // Adds the columns a store written by an older ferretd lacks.
  absl::Status Migrate() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // A passive WAL checkpoint when the WAL holds at least `pages` pages.
  void MaybeCheckpointWal(int pages) ABSL_LOCKS_EXCLUDED(wal_mu_);

  static constexpr int kWalPages = 1000;  // SQLite's own default threshold
  // A background snapshot larger than this is written in parts of this size (SaveSnapshot).
  static constexpr std::size_t kSnapshotPartBytes = std::size_t{256} * 1024;
  StoreLock lock_;  // first: held until both connections are closed
  absl::Mutex mu_ ABSL_ACQUIRED_BEFORE(wal_mu_);
  sqlite3* db_ ABSL_GUARDED_BY(mu_);
  absl::Mutex wal_mu_;
  sqlite3* wal_db_ ABSL_GUARDED_BY(wal_mu_) = nullptr;
  std::atomic<int> wal_pages_{0};
};

}  // namespace ferret::server

// SqliteSessionStore: the embedded SessionStore, one SQLite file in WAL mode with
// synchronous=FULL, so that a step the server acknowledged survives a power cut. One
// connection, guarded by a mutex (SQLite serialises writers anyway).
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "server/store/session_store.h"

struct sqlite3;

namespace ferret::server {

class SqliteSessionStore final : public SessionStore {
 public:
  // Opens (creating when missing) the file at `path` and its schema. UNAVAILABLE with SQLite's
  // message when the file cannot be opened or is not a ferret store.
  static absl::StatusOr<std::unique_ptr<SqliteSessionStore>> Open(const std::string& path);
  ~SqliteSessionStore() override;
  SqliteSessionStore(const SqliteSessionStore&) = delete;
  SqliteSessionStore& operator=(const SqliteSessionStore&) = delete;

  absl::Status CreateSession(const StoredSession& session) override;
  absl::Status CommitStep(const StoredSession& session, const StoredStep& step,
                          std::string_view snapshot) override;
  absl::Status UpdateSession(const StoredSession& session) override;
  absl::StatusOr<std::vector<StoredSession>> LoadSessions() override;
  absl::StatusOr<std::optional<std::string>> LoadSnapshot(const std::string& id) override;
  absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) override;
  absl::Status DropSnapshot(const std::string& id) override;

 private:
  explicit SqliteSessionStore(sqlite3* db) : db_(db) {}
  absl::Status Exec(const char* sql);
  absl::Status WriteSession(const StoredSession& s, bool insert);

  std::mutex mu_;
  sqlite3* db_;
};

}  // namespace ferret::server

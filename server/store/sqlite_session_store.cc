#include "server/store/sqlite_session_store.h"

#include <sqlite3.h>

#include <fmt/format.h>

namespace ferret::server {
namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS sessions (
  id TEXT PRIMARY KEY,
  owner TEXT NOT NULL,
  request_id TEXT NOT NULL,
  config BLOB NOT NULL,
  seed INTEGER NOT NULL,
  state INTEGER NOT NULL,
  outcome INTEGER NOT NULL,
  created_at REAL NOT NULL,
  updated_at REAL NOT NULL,
  next_sequence INTEGER NOT NULL,
  steps INTEGER NOT NULL,
  next_action_id INTEGER NOT NULL,
  pending_override BLOB NOT NULL,
  restoring INTEGER NOT NULL DEFAULT 0,
  failure TEXT NOT NULL DEFAULT ''
);
-- A repeated CreateSession finds the session its request id made (FindRequest).
CREATE INDEX IF NOT EXISTS sessions_by_request ON sessions (owner, request_id);
CREATE TABLE IF NOT EXISTS steps (
  session_id TEXT NOT NULL,
  sequence INTEGER NOT NULL,
  completed_at REAL NOT NULL,
  observation TEXT NOT NULL,
  action TEXT NOT NULL,
  reward REAL NOT NULL,
  planning_seconds REAL NOT NULL,
  queue_seconds REAL NOT NULL,
  reply BLOB NOT NULL,
  redo BLOB NOT NULL DEFAULT x'',
  PRIMARY KEY (session_id, sequence)
);
-- `parts` 0: the snapshot is `bytes`; otherwise it is the `parts` rows of snapshot_parts with
-- its session and sequence, in order (SaveSnapshot).
CREATE TABLE IF NOT EXISTS snapshots (
  session_id TEXT PRIMARY KEY,
  bytes BLOB NOT NULL,
  sequence INTEGER NOT NULL DEFAULT 0,
  parts INTEGER NOT NULL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS snapshot_parts (
  session_id TEXT NOT NULL,
  sequence INTEGER NOT NULL,
  part INTEGER NOT NULL,
  bytes BLOB NOT NULL,
  PRIMARY KEY (session_id, sequence, part)
);
CREATE TABLE IF NOT EXISTS step_frames (
  session_id TEXT NOT NULL,
  sequence INTEGER NOT NULL,
  frame BLOB NOT NULL,
  PRIMARY KEY (session_id, sequence)
);
)sql";

// A prepared statement that finalizes itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    rc_ = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  absl::Status status() const {
    if (rc_ == SQLITE_OK) return absl::OkStatus();
    return absl::UnavailableError(fmt::format("store: {}", sqlite3_errmsg(db_)));
  }
  void Bind(int i, const std::string& text) {
    sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  // An empty view is an empty blob (SQLite binds a null pointer as NULL).
  void BindBlob(int i, std::string_view bytes) {
    sqlite3_bind_blob64(stmt_, i, bytes.data() != nullptr ? bytes.data() : "", bytes.size(),
                        SQLITE_TRANSIENT);
  }
  // Without SQLite's copy: `bytes` must outlive the statement.
  void BindBlobUncopied(int i, std::string_view bytes) {
    sqlite3_bind_blob64(stmt_, i, bytes.data() != nullptr ? bytes.data() : "", bytes.size(),
                        SQLITE_STATIC);
  }
  void Bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void Bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return sqlite3_step(stmt_); }
  std::string Text(int i) const {
    const auto* p = static_cast<const char*>(sqlite3_column_blob(stmt_, i));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, i)))
             : std::string();
  }
  std::int64_t Int(int i) const { return sqlite3_column_int64(stmt_, i); }
  double Real(int i) const { return sqlite3_column_double(stmt_, i); }
  absl::Status Error() const {
    return absl::UnavailableError(fmt::format("store: {}", sqlite3_errmsg(db_)));
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int rc_ = SQLITE_OK;
};

constexpr const char* kSelectStep =
    "SELECT sequence, completed_at, observation, action, reward, planning_seconds, "
    "queue_seconds, reply, redo FROM steps";
// The same with each step's frame stored apart (SaveFrame).
constexpr const char* kSelectStepWithFrame =
    "SELECT s.sequence, s.completed_at, s.observation, s.action, s.reward, s.planning_seconds, "
    "s.queue_seconds, s.reply, s.redo, f.frame FROM steps s LEFT JOIN step_frames f ON "
    "f.session_id = s.session_id AND f.sequence = s.sequence";

// A row of kSelectStep.
StoredStep ReadStep(const Statement& st) {
  StoredStep s;
  s.sequence = static_cast<std::uint64_t>(st.Int(0));
  s.completed_at = st.Real(1);
  s.observation = st.Text(2);
  s.action = st.Text(3);
  s.reward = st.Real(4);
  s.planning_seconds = st.Real(5);
  s.queue_seconds = st.Real(6);
  s.reply = st.Text(7);
  s.redo = st.Text(8);
  return s;
}

StoredStep ReadStepWithFrame(const Statement& st) {
  StoredStep s = ReadStep(st);
  s.frame = st.Text(9);
  return s;
}

}  // namespace

absl::StatusOr<std::unique_ptr<SqliteSessionStore>> SqliteSessionStore::Open(
    const std::string& path) {
  auto open = [&path](sqlite3** db) -> absl::Status {
    const int rc =
        sqlite3_open_v2(path.c_str(), db,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc == SQLITE_OK) {
      sqlite3_busy_timeout(*db, 5000);
      // A small page cache (256 KiB, not SQLite's 2 MB): the store appends rows and writes
      // blobs once, so a larger cache saves no reads, while its pages, allocated one by one
      // as the file grows, stay scattered among the sessions' memory and keep the freed pages
      // around them from going back to the system. Measured with 64 sessions opened, closed
      // and evicted: RSS 113-120 MB after them against 110-111; commit latency unchanged.
      sqlite3_exec(*db, "PRAGMA cache_size=-256;", nullptr, nullptr, nullptr);
      return absl::OkStatus();
    }
    std::string message = *db ? sqlite3_errmsg(*db) : sqlite3_errstr(rc);
    sqlite3_close(*db);
    *db = nullptr;
    return absl::UnavailableError(fmt::format("cannot open store '{}': {}", path, message));
  };
  auto held = StoreLock::Acquire(path);
  if (!held.ok()) return held.status();
  sqlite3* db = nullptr;
  if (absl::Status s = open(&db); !s.ok()) return s;
  std::unique_ptr<SqliteSessionStore> store(new SqliteSessionStore(*std::move(held), db));
  // Not shared yet; locked as every later use is.
  absl::MutexLock lock(&store->mu_);
  absl::MutexLock wal_lock(&store->wal_mu_);
  // WAL checkpoints are run by MaybeCheckpointWal, not by whichever commit crosses the
  // threshold (that commit would wait for the copy and a second fsync).
  for (const char* sql :
       {"PRAGMA journal_mode=WAL;", "PRAGMA synchronous=FULL;", "PRAGMA wal_autocheckpoint=0;",
        // the WAL file is cut back to this after a checkpoint
        "PRAGMA journal_size_limit=67108864;",
        // Debian builds SQLite to overwrite what is deleted: every snapshot part and frame the
        // store deletes would be written again as zeros (a 256 KiB part: 10 ms of writes).
        "PRAGMA secure_delete=FAST;", kSchema}) {
    if (absl::Status s = store->Exec(sql); !s.ok()) {
      return absl::UnavailableError(
          fmt::format("cannot open store '{}': {}", path, std::string(s.message())));
    }
  }
  if (absl::Status s = store->Migrate(); !s.ok()) {
    return absl::UnavailableError(
        fmt::format("cannot open store '{}': {}", path, std::string(s.message())));
  }
  if (absl::Status s = open(&store->wal_db_); !s.ok()) return s;
  // A connection learns that the file is in WAL mode when it first reads it.
  if (sqlite3_exec(store->wal_db_, "PRAGMA journal_mode=WAL;", nullptr, nullptr, nullptr) !=
      SQLITE_OK) {
    return absl::UnavailableError(
        fmt::format("cannot open store '{}': {}", path, sqlite3_errmsg(store->wal_db_)));
  }
  sqlite3_wal_hook(
      db,
      [](void* self, sqlite3*, const char*, int pages) {
        static_cast<SqliteSessionStore*>(self)->wal_pages_.store(pages);
        return SQLITE_OK;
      },
      store.get());
  return store;
}

SqliteSessionStore::~SqliteSessionStore() {
  sqlite3_close(wal_db_);
  sqlite3_close(db_);
}

void SqliteSessionStore::Maintain() { MaybeCheckpointWal(kWalPages); }

void SqliteSessionStore::MaybeCheckpointWal(int pages) {
  if (wal_pages_.load() < pages) return;
  absl::MutexLock lock(&wal_mu_);
  // PASSIVE: copies what it can without blocking the writer; the WAL is then reused from its
  // start by the next commit.
  const int rc =
      sqlite3_wal_checkpoint_v2(wal_db_, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
  if (rc == SQLITE_OK) wal_pages_.store(0);
}

absl::Status SqliteSessionStore::Exec(const char* sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &error) != SQLITE_OK) {
    std::string message = error ? error : sqlite3_errmsg(db_);
    sqlite3_free(error);
    return absl::UnavailableError(fmt::format("store: {}", message));
  }
  return absl::OkStatus();
}

absl::Status SqliteSessionStore::Migrate() {
  auto has_column = [this](const char* table, const char* column)
                        ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
                          Statement st(db_, fmt::format("PRAGMA table_info({})", table).c_str());
                          while (st.Step() == SQLITE_ROW) {
                            if (st.Text(1) == column) return true;
                          }
                          return false;
                        };
  if (!has_column("steps", "redo")) {
    if (absl::Status s = Exec("ALTER TABLE steps ADD COLUMN redo BLOB NOT NULL DEFAULT x'';");
        !s.ok()) {
      return s;
    }
  }
  if (!has_column("sessions", "restoring")) {
    if (absl::Status s =
            Exec("ALTER TABLE sessions ADD COLUMN restoring INTEGER NOT NULL DEFAULT 0;"
                 "ALTER TABLE sessions ADD COLUMN failure TEXT NOT NULL DEFAULT '';");
        !s.ok()) {
      return s;
    }
  }
  if (!has_column("snapshots", "sequence")) {
    // Snapshots written before redo records were taken after the session's last step.
    if (absl::Status s =
            Exec("ALTER TABLE snapshots ADD COLUMN sequence INTEGER NOT NULL DEFAULT 0;"
                 "UPDATE snapshots SET sequence = COALESCE((SELECT MAX(sequence) FROM steps "
                 "WHERE steps.session_id = snapshots.session_id), 0);");
        !s.ok()) {
      return s;
    }
  }
  if (!has_column("snapshots", "parts")) {
    if (absl::Status s = Exec("ALTER TABLE snapshots ADD COLUMN parts INTEGER NOT NULL DEFAULT 0;");
        !s.ok()) {
      return s;
    }
  }
  return absl::OkStatus();
}

absl::Status SqliteSessionStore::WriteSnapshot(const std::string& id, std::uint64_t sequence,
                                               std::string_view snapshot) {
  if (absl::Status s = PointSnapshot(id, sequence, snapshot, 0); !s.ok()) return s;
  // The frames and parts the stored snapshot covers are never read again; a sensor step's
  // frame is megabytes.
  for (const char* sql : {"DELETE FROM step_frames WHERE session_id = ?1 AND sequence <= (SELECT "
                          "sequence FROM snapshots WHERE session_id = ?1)",
                          "DELETE FROM snapshot_parts WHERE session_id = ?1 AND sequence < (SELECT "
                          "sequence FROM snapshots WHERE session_id = ?1)"}) {
    Statement drop(db_, sql);
    if (absl::Status e = drop.status(); !e.ok()) return e;
    drop.Bind(1, id);
    if (drop.Step() != SQLITE_DONE) return drop.Error();
  }
  return absl::OkStatus();
}

absl::Status SqliteSessionStore::WriteSession(const StoredSession& s, bool insert) {
  const char* sql =
      insert ? "INSERT INTO sessions (owner, request_id, config, seed, state, outcome, "
               "created_at, updated_at, next_sequence, steps, next_action_id, pending_override, "
               "restoring, failure, id) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, "
               "?12, ?14, ?15, ?13)"
             // The configuration stays as CreateSession wrote it (session_store.h).
             : "UPDATE sessions SET owner = ?1, request_id = ?2, seed = ?4, "
               "state = ?5, outcome = ?6, created_at = ?7, updated_at = ?8, next_sequence = ?9, "
               "steps = ?10, next_action_id = ?11, pending_override = ?12, restoring = ?14, "
               "failure = ?15 WHERE id = ?13";
  Statement st(db_, sql);
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, s.owner);
  st.Bind(2, s.request_id);
  if (insert) st.BindBlob(3, s.config);
  st.Bind(4, static_cast<std::int64_t>(s.seed));
  st.Bind(5, static_cast<std::int64_t>(s.state));
  st.Bind(6, static_cast<std::int64_t>(s.outcome));
  st.Bind(7, s.created_at);
  st.Bind(8, s.updated_at);
  st.Bind(9, static_cast<std::int64_t>(s.next_sequence));
  st.Bind(10, static_cast<std::int64_t>(s.steps));
  st.Bind(11, static_cast<std::int64_t>(s.next_action_id));
  st.BindBlob(12, s.pending_override);
  st.Bind(13, s.id);
  st.Bind(14, static_cast<std::int64_t>(s.restore_attempts));
  st.Bind(15, s.failure);
  const int rc = st.Step();
  if (rc == SQLITE_CONSTRAINT) {
    return absl::AlreadyExistsError(fmt::format("session '{}' exists", s.id));
  }
  if (rc != SQLITE_DONE) return st.Error();
  if (!insert && sqlite3_changes(db_) == 0) {
    return absl::NotFoundError(fmt::format("session '{}' is not in the store", s.id));
  }
  return absl::OkStatus();
}

absl::Status SqliteSessionStore::CreateSession(const StoredSession& session) {
  absl::MutexLock lock(&mu_);
  return WriteSession(session, true);
}

absl::Status SqliteSessionStore::UpdateSession(const StoredSession& session) {
  absl::MutexLock lock(&mu_);
  return WriteSession(session, false);
}

absl::Status SqliteSessionStore::CommitStep(const StoredSession& session, const StoredStep& step,
                                            std::optional<std::string_view> snapshot) {
  // Without a snapshot or a redo record: the step completes one stored before with its redo
  // record, which stays (or which a snapshot covering the step dropped meanwhile).
  const bool completes = !snapshot && step.redo.empty();
  absl::MutexLock lock(&mu_);
  auto body = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) -> absl::Status {
    if (absl::Status s = WriteSession(session, false); !s.ok()) return s;
    Statement st(db_, completes
                          ? "UPDATE steps SET completed_at = ?3, observation = ?4, action = ?5, "
                            "reward = ?6, planning_seconds = ?7, queue_seconds = ?8, reply = ?9 "
                            "WHERE session_id = ?1 AND sequence = ?2"
                          : "INSERT OR REPLACE INTO steps (session_id, sequence, completed_at, "
                            "observation, action, reward, planning_seconds, queue_seconds, reply, "
                            "redo) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)");
    if (absl::Status e = st.status(); !e.ok()) return e;
    st.Bind(1, session.id);
    st.Bind(2, static_cast<std::int64_t>(step.sequence));
    st.Bind(3, step.completed_at);
    st.Bind(4, step.observation);
    st.Bind(5, step.action);
    st.Bind(6, step.reward);
    st.Bind(7, step.planning_seconds);
    st.Bind(8, step.queue_seconds);
    st.BindBlob(9, step.reply);
    if (!completes) st.BindBlob(10, step.redo);
    if (st.Step() != SQLITE_DONE) return st.Error();
    if (completes && sqlite3_changes(db_) == 0) {
      return absl::InvalidArgumentError(
          "a step committed without a snapshot needs its redo record (the step is not stored)");
    }
    if (!snapshot) return absl::OkStatus();
    return WriteSnapshot(session.id, step.sequence, *snapshot);
  };
  absl::Status s = InTransaction(body);
  // Maintain() checkpoints the WAL; this is the bound when nobody calls it.
  MaybeCheckpointWal(16 * kWalPages);
  return s;
}

absl::Status SqliteSessionStore::InTransaction(const std::function<absl::Status()>& body) {
  if (absl::Status s = Exec("BEGIN IMMEDIATE;"); !s.ok()) return s;
  absl::Status s = body();
  if (!s.ok()) {
    (void)Exec("ROLLBACK;");
    return s;
  }
  s = Exec("COMMIT;");
  if (!s.ok() && sqlite3_get_autocommit(db_) == 0) {
    // A COMMIT that fails (SQLITE_BUSY, an I/O error) may leave the transaction open, and
    // every later BEGIN would fail with it: nothing of `body` is stored, and nothing else is.
    (void)Exec("ROLLBACK;");
  }
  return s;
}

namespace {

constexpr const char* kSessionColumns =
    "SELECT id, owner, request_id, config, seed, state, outcome, created_at, updated_at, "
    "next_sequence, steps, next_action_id, pending_override, restoring, failure FROM sessions";

StoredSession ReadSession(Statement& st) {
  StoredSession s;
  s.id = st.Text(0);
  s.owner = st.Text(1);
  s.request_id = st.Text(2);
  s.config = st.Text(3);
  s.seed = static_cast<std::uint64_t>(st.Int(4));
  s.state = static_cast<int>(st.Int(5));
  s.outcome = static_cast<int>(st.Int(6));
  s.created_at = st.Real(7);
  s.updated_at = st.Real(8);
  s.next_sequence = static_cast<std::uint64_t>(st.Int(9));
  s.steps = static_cast<std::uint32_t>(st.Int(10));
  s.next_action_id = static_cast<std::uint64_t>(st.Int(11));
  s.pending_override = st.Text(12);
  s.restore_attempts = static_cast<std::uint32_t>(st.Int(13));
  s.failure = st.Text(14);
  return s;
}

}  // namespace

absl::StatusOr<std::vector<StoredSession>> SqliteSessionStore::LoadSessions() {
  absl::MutexLock lock(&mu_);
  const std::string sql = std::string(kSessionColumns) + " ORDER BY created_at, id";
  Statement st(db_, sql.c_str());
  if (absl::Status e = st.status(); !e.ok()) return e;
  std::vector<StoredSession> out;
  int rc = 0;
  while ((rc = st.Step()) == SQLITE_ROW) out.push_back(ReadSession(st));
  if (rc != SQLITE_DONE) return st.Error();
  return out;
}

absl::StatusOr<StoredSession> SqliteSessionStore::LoadSession(const std::string& id) {
  absl::MutexLock lock(&mu_);
  const std::string sql = std::string(kSessionColumns) + " WHERE id = ?1";
  Statement st(db_, sql.c_str());
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  const int rc = st.Step();
  if (rc == SQLITE_ROW) return ReadSession(st);
  if (rc != SQLITE_DONE) return st.Error();
  return absl::NotFoundError("no session '" + id.substr(0, 64) + "'");
}

absl::StatusOr<std::optional<StoredSession>> SqliteSessionStore::FindRequest(
    const std::string& owner, const std::string& request_id) {
  absl::MutexLock lock(&mu_);
  const std::string sql =
      std::string(kSessionColumns) + " WHERE owner = ?1 AND request_id = ?2 LIMIT 1";
  Statement st(db_, sql.c_str());
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, owner);
  st.Bind(2, request_id);
  const int rc = st.Step();
  if (rc == SQLITE_ROW) return std::optional<StoredSession>(ReadSession(st));
  if (rc != SQLITE_DONE) return st.Error();
  return std::nullopt;
}

absl::Status SqliteSessionStore::PointSnapshot(const std::string& id, std::uint64_t sequence,
                                               std::string_view bytes, std::size_t parts) {
  Statement st(db_,
               "INSERT INTO snapshots (session_id, sequence, bytes, parts) VALUES (?1, ?2, ?3, ?4) "
               "ON CONFLICT (session_id) DO UPDATE SET sequence = excluded.sequence, "
               "bytes = excluded.bytes, parts = excluded.parts "
               "WHERE excluded.sequence > snapshots.sequence");
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  st.Bind(2, static_cast<std::int64_t>(sequence));
  st.BindBlob(3, bytes);
  st.Bind(4, static_cast<std::int64_t>(parts));
  if (st.Step() != SQLITE_DONE) return st.Error();
  // The redo records the stored snapshot covers are never read again.
  Statement drop(db_,
                 "UPDATE steps SET redo = x'' WHERE session_id = ?1 AND length(redo) > 0 AND "
                 "sequence <= (SELECT sequence FROM snapshots WHERE session_id = ?1)");
  if (absl::Status e = drop.status(); !e.ok()) return e;
  drop.Bind(1, id);
  if (drop.Step() != SQLITE_DONE) return drop.Error();
  return absl::OkStatus();
}

absl::Status SqliteSessionStore::SaveSnapshot(const std::string& id, std::uint64_t sequence,
                                              std::string_view snapshot) {
  if (snapshot.size() <= kSnapshotPartBytes) {
    absl::MutexLock lock(&mu_);
    return InTransaction(
        [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) { return WriteSnapshot(id, sequence, snapshot); });
  }
  // In parts, each its own transaction, so that a step's commit waits for one part at most
  // (not for megabytes); the row points to them once all are stored. Parts of a write that
  // never got that far are at a sequence the row does not name: unread, and deleted by a later
  // snapshot.
  const std::size_t parts = (snapshot.size() + kSnapshotPartBytes - 1) / kSnapshotPartBytes;
  for (std::size_t i = 0; i < parts; ++i) {
    absl::MutexLock lock(&mu_);
    Statement st(db_,
                 "INSERT OR REPLACE INTO snapshot_parts (session_id, sequence, part, bytes) "
                 "VALUES (?1, ?2, ?3, ?4)");
    if (absl::Status e = st.status(); !e.ok()) return e;
    st.Bind(1, id);
    st.Bind(2, static_cast<std::int64_t>(sequence));
    st.Bind(3, static_cast<std::int64_t>(i));
    // Not copied into a 256 KiB buffer of malloc's per part.
    st.BindBlobUncopied(4, snapshot.substr(i * kSnapshotPartBytes, kSnapshotPartBytes));
    if (st.Step() != SQLITE_DONE) return st.Error();
  }
  {
    absl::MutexLock lock(&mu_);
    if (absl::Status s = InTransaction([&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
          return PointSnapshot(id, sequence, {}, parts);
        });
        !s.ok()) {
      return s;
    }
  }
  // What the stored snapshot covers, a row per transaction for the same reason (an older
  // snapshot's parts, the frames of the steps before it; this one's parts when a newer one
  // was stored meanwhile).
  if (absl::Status s = DeleteEach(id,
                                  "SELECT rowid FROM step_frames WHERE session_id = ?1 AND "
                                  "sequence <= (SELECT sequence FROM snapshots WHERE session_id "
                                  "= ?1) LIMIT 1",
                                  "step_frames");
      !s.ok()) {
    return s;
  }
  return DeleteEach(id,
                    "SELECT rowid FROM snapshot_parts WHERE session_id = ?1 AND sequence < (SELECT "
                    "sequence FROM snapshots WHERE session_id = ?1) LIMIT 1",
                    "snapshot_parts");
}

absl::Status SqliteSessionStore::DeleteEach(const std::string& id, const char* select_one,
                                            const char* table) {
  const std::string sql = fmt::format("DELETE FROM {} WHERE rowid = ({})", table, select_one);
  while (true) {
    absl::MutexLock lock(&mu_);
    Statement st(db_, sql.c_str());
    if (absl::Status e = st.status(); !e.ok()) return e;
    st.Bind(1, id);
    if (st.Step() != SQLITE_DONE) return st.Error();
    if (sqlite3_changes(db_) == 0) return absl::OkStatus();
  }
}

absl::StatusOr<std::optional<StoredSnapshot>> SqliteSessionStore::LoadSnapshot(
    const std::string& id) {
  absl::MutexLock lock(&mu_);
  Statement st(db_, "SELECT sequence, bytes, parts FROM snapshots WHERE session_id = ?1");
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  const int rc = st.Step();
  if (rc == SQLITE_DONE) return std::optional<StoredSnapshot>();
  if (rc != SQLITE_ROW) return st.Error();
  StoredSnapshot snapshot{static_cast<std::uint64_t>(st.Int(0)), st.Text(1)};
  const std::int64_t parts = st.Int(2);
  if (parts == 0) return std::optional<StoredSnapshot>(std::move(snapshot));
  Statement read(db_,
                 "SELECT part, bytes FROM snapshot_parts WHERE session_id = ?1 AND sequence = ?2 "
                 "AND part < ?3 ORDER BY part");
  if (absl::Status e = read.status(); !e.ok()) return e;
  read.Bind(1, id);
  read.Bind(2, static_cast<std::int64_t>(snapshot.sequence));
  read.Bind(3, parts);
  std::int64_t next = 0;
  int step = 0;
  while ((step = read.Step()) == SQLITE_ROW && read.Int(0) == next) {
    snapshot.bytes += read.Text(1);
    ++next;
  }
  if (step != SQLITE_ROW && step != SQLITE_DONE) return read.Error();
  if (next != parts) {
    return absl::DataLossError(
        fmt::format("store: the snapshot of session {} after step {} has {} of its {} parts", id,
                    snapshot.sequence, next, parts));
  }
  return std::optional<StoredSnapshot>(std::move(snapshot));
}

absl::StatusOr<std::optional<StoredStep>> SqliteSessionStore::LoadLastStep(const std::string& id) {
  absl::MutexLock lock(&mu_);
  Statement st(
      db_,
      fmt::format("{} WHERE session_id = ?1 ORDER BY sequence DESC LIMIT 1", kSelectStep).c_str());
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  const int rc = st.Step();
  if (rc == SQLITE_DONE) return std::optional<StoredStep>();
  if (rc != SQLITE_ROW) return st.Error();
  return std::optional<StoredStep>(ReadStep(st));
}

absl::StatusOr<std::vector<StoredStep>> SqliteSessionStore::LoadStepsAfter(const std::string& id,
                                                                           std::uint64_t sequence) {
  absl::MutexLock lock(&mu_);
  Statement st(db_, fmt::format("{} WHERE s.session_id = ?1 AND s.sequence > ?2 ORDER BY "
                                "s.sequence",
                                kSelectStepWithFrame)
                        .c_str());
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  st.Bind(2, static_cast<std::int64_t>(sequence));
  std::vector<StoredStep> out;
  int rc = 0;
  while ((rc = st.Step()) == SQLITE_ROW) out.push_back(ReadStepWithFrame(st));
  if (rc != SQLITE_DONE) return st.Error();
  return out;
}

absl::Status SqliteSessionStore::DropSnapshot(const std::string& id) {
  {
    absl::MutexLock lock(&mu_);
    Statement st(db_, "DELETE FROM snapshots WHERE session_id = ?1");
    if (absl::Status e = st.status(); !e.ok()) return e;
    st.Bind(1, id);
    if (st.Step() != SQLITE_DONE) return st.Error();
  }
  // Unread from now on; a row per transaction (SaveSnapshot).
  if (absl::Status s = DeleteEach(id, "SELECT rowid FROM step_frames WHERE session_id = ?1 LIMIT 1",
                                  "step_frames");
      !s.ok()) {
    return s;
  }
  return DeleteEach(id, "SELECT rowid FROM snapshot_parts WHERE session_id = ?1 LIMIT 1",
                    "snapshot_parts");
}

absl::Status SqliteSessionStore::SaveFrame(const std::string& id, std::uint64_t sequence,
                                           std::string_view frame) {
  absl::MutexLock lock(&mu_);
  Statement st(db_,
               "INSERT OR REPLACE INTO step_frames (session_id, sequence, frame) VALUES (?1, ?2, "
               "?3)");
  if (absl::Status e = st.status(); !e.ok()) return e;
  st.Bind(1, id);
  st.Bind(2, static_cast<std::int64_t>(sequence));
  st.BindBlob(3, frame);
  if (st.Step() != SQLITE_DONE) return st.Error();
  return absl::OkStatus();
}

}  // namespace ferret::server

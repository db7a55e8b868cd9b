#include "server/store/postgres_session_store.h"

#include <unistd.h>

#include <functional>
#include <utility>

#include <fmt/format.h>
#include <pqxx/pqxx>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace ferret::server {
namespace {

// The tables of sqlite_session_store.cc, in PostgreSQL's types; unsigned 64-bit numbers are
// stored as BIGINT with the same bits.
constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS sessions (
  id TEXT PRIMARY KEY,
  owner TEXT NOT NULL,
  request_id TEXT NOT NULL,
  config BYTEA NOT NULL,
  seed BIGINT NOT NULL,
  state INTEGER NOT NULL,
  outcome INTEGER NOT NULL,
  created_at DOUBLE PRECISION NOT NULL,
  updated_at DOUBLE PRECISION NOT NULL,
  next_sequence BIGINT NOT NULL,
  steps BIGINT NOT NULL,
  next_action_id BIGINT NOT NULL,
  pending_override BYTEA NOT NULL,
  restoring BOOLEAN NOT NULL DEFAULT FALSE,
  failure TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS steps (
  session_id TEXT NOT NULL,
  sequence BIGINT NOT NULL,
  completed_at DOUBLE PRECISION NOT NULL,
  observation TEXT NOT NULL,
  action TEXT NOT NULL,
  reward DOUBLE PRECISION NOT NULL,
  planning_seconds DOUBLE PRECISION NOT NULL,
  queue_seconds DOUBLE PRECISION NOT NULL,
  reply BYTEA NOT NULL,
  redo BYTEA NOT NULL DEFAULT '',
  PRIMARY KEY (session_id, sequence)
);
CREATE TABLE IF NOT EXISTS snapshots (
  session_id TEXT PRIMARY KEY,
  sequence BIGINT NOT NULL,
  bytes BYTEA NOT NULL
);
CREATE TABLE IF NOT EXISTS step_frames (
  session_id TEXT NOT NULL,
  sequence BIGINT NOT NULL,
  frame BYTEA NOT NULL,
  PRIMARY KEY (session_id, sequence)
);
)sql";

constexpr const char* kSessionColumns =
    "id, owner, request_id, config, seed, state, outcome, created_at, updated_at, "
    "next_sequence, steps, next_action_id, pending_override, restoring, failure";
constexpr const char* kStepColumns =
    "s.sequence, s.completed_at, s.observation, s.action, s.reward, s.planning_seconds, "
    "s.queue_seconds, s.reply, s.redo";

std::int64_t Signed(std::uint64_t v) { return static_cast<std::int64_t>(v); }
std::uint64_t Unsigned(const pqxx::field& f) {
  return static_cast<std::uint64_t>(f.as<std::int64_t>());
}

pqxx::binarystring Bytes(std::string_view s) { return pqxx::binarystring(s.data(), s.size()); }
std::string Bytes(const pqxx::field& f) { return pqxx::binarystring(f).str(); }

StoredSession ReadSession(const pqxx::row& r) {
  StoredSession s;
  s.id = r[0].as<std::string>();
  s.owner = r[1].as<std::string>();
  s.request_id = r[2].as<std::string>();
  s.config = Bytes(r[3]);
  s.seed = Unsigned(r[4]);
  s.state = r[5].as<int>();
  s.outcome = r[6].as<int>();
  s.created_at = r[7].as<double>();
  s.updated_at = r[8].as<double>();
  s.next_sequence = Unsigned(r[9]);
  s.steps = static_cast<std::uint32_t>(r[10].as<std::int64_t>());
  s.next_action_id = Unsigned(r[11]);
  s.pending_override = Bytes(r[12]);
  s.restoring = r[13].as<bool>();
  s.failure = r[14].as<std::string>();
  return s;
}

StoredStep ReadStep(const pqxx::row& r) {
  StoredStep s;
  s.sequence = Unsigned(r[0]);
  s.completed_at = r[1].as<double>();
  s.observation = r[2].as<std::string>();
  s.action = r[3].as<std::string>();
  s.reward = r[4].as<double>();
  s.planning_seconds = r[5].as<double>();
  s.queue_seconds = r[6].as<double>();
  s.reply = Bytes(r[7]);
  s.redo = Bytes(r[8]);
  return s;
}

void WriteSession(pqxx::work& w, const StoredSession& s, bool insert) {
  const std::string sql =
      insert ? fmt::format(
                   "INSERT INTO sessions ({}) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, "
                   "$10, $11, $12, $13, $14, $15)",
                   kSessionColumns)
             : "UPDATE sessions SET owner = $2, request_id = $3, config = $4, seed = $5, state = "
               "$6, outcome = $7, created_at = $8, updated_at = $9, next_sequence = $10, steps = "
               "$11, next_action_id = $12, pending_override = $13, restoring = $14, failure = $15 "
               "WHERE id = $1";
  w.exec_params(sql, s.id, s.owner, s.request_id, Bytes(s.config), Signed(s.seed), s.state,
                s.outcome, s.created_at, s.updated_at, Signed(s.next_sequence),
                static_cast<std::int64_t>(s.steps), Signed(s.next_action_id),
                Bytes(s.pending_override), s.restoring, s.failure);
}

// The snapshot, and the redo records and frames it covers dropped (sqlite_session_store.cc).
void WriteSnapshot(pqxx::work& w, const std::string& id, std::uint64_t sequence,
                   std::string_view snapshot) {
  w.exec_params(
      "INSERT INTO snapshots (session_id, sequence, bytes) VALUES ($1, $2, $3) ON CONFLICT "
      "(session_id) DO UPDATE SET sequence = excluded.sequence, bytes = excluded.bytes WHERE "
      "excluded.sequence > snapshots.sequence",
      id, Signed(sequence), Bytes(snapshot));
  w.exec_params(
      "UPDATE steps SET redo = '' WHERE session_id = $1 AND length(redo) > 0 AND sequence <= "
      "(SELECT sequence FROM snapshots WHERE session_id = $1)",
      id);
  w.exec_params(
      "DELETE FROM step_frames WHERE session_id = $1 AND sequence <= (SELECT sequence FROM "
      "snapshots WHERE session_id = $1)",
      id);
}

}  // namespace

// The advisory lock's connection and the others, handed out one call at a time.
class PostgresSessionStore::Pool {
 public:
  Pool(std::string url, std::unique_ptr<pqxx::connection> lock_holder, int size)
      : url_(std::move(url)),
        holder_pid_(lock_holder->backendpid()),
        lock_holder_(std::move(lock_holder)) {
    for (int i = 0; i < size; ++i) free_.push_back(nullptr);  // opened on first use
  }

  // Inside a writing transaction: the backend holding the store's lock is still there, so no
  // other ferretd can have taken the store (a server restart ends it, and the store is
  // refused from then on).
  void Fence(pqxx::work& w) const {
    if (w.exec_params("SELECT 1 FROM pg_locks WHERE locktype = 'advisory' AND granted AND pid = $1",
                      holder_pid_)
            .empty()) {
      throw std::runtime_error(
          "the connection holding the store's lock was lost (the server restarted?); restart "
          "ferretd");
    }
  }

  // `body` on a connection of the pool; a library exception becomes UNAVAILABLE with its
  // message (the transaction, if any, was rolled back), a broken connection is dropped.
  absl::Status Run(const std::function<absl::Status(pqxx::connection&)>& body) {
    std::unique_ptr<pqxx::connection> c = Take();
    absl::Status status;
    bool broken = false;
    try {
      if (c == nullptr) c = std::make_unique<pqxx::connection>(url_);
      status = body(*c);
    } catch (const pqxx::broken_connection& e) {
      broken = true;
      status = absl::UnavailableError(fmt::format("store: {}", e.what()));
    } catch (const std::exception& e) {
      status = absl::UnavailableError(fmt::format("store: {}", e.what()));
    }
    if (broken || (c != nullptr && !c->is_open())) c.reset();
    Give(std::move(c));
    return status;
  }

 private:
  std::unique_ptr<pqxx::connection> Take() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](std::vector<std::unique_ptr<pqxx::connection>>* f) { return !f->empty(); }, &free_));
    std::unique_ptr<pqxx::connection> c = std::move(free_.back());
    free_.pop_back();
    return c;
  }
  void Give(std::unique_ptr<pqxx::connection> c) {
    absl::MutexLock lock(&mu_);
    free_.push_back(std::move(c));
  }

  const std::string url_;
  const int holder_pid_;
  const std::unique_ptr<pqxx::connection> lock_holder_;  // not used after Open: it holds the lock
  absl::Mutex mu_;
  // Free slots; null: not opened yet, or dropped after it broke.
  std::vector<std::unique_ptr<pqxx::connection>> free_ ABSL_GUARDED_BY(mu_);
};

absl::StatusOr<std::unique_ptr<PostgresSessionStore>> PostgresSessionStore::Open(
    const std::string& url, int connections) {
  if (connections < 1) {
    return absl::InvalidArgumentError(
        fmt::format("a PostgreSQL store needs at least one connection, not {}", connections));
  }
  std::unique_ptr<pqxx::connection> holder;
  try {
    holder = std::make_unique<pqxx::connection>(url);
    pqxx::nontransaction n(*holder);
    // Named, so that a refused ferretd can say which one holds the store.
    char host[256] = {};
    (void)::gethostname(host, sizeof(host) - 1);
    n.exec_params("SELECT set_config('application_name', $1, false)",
                  fmt::format("ferretd pid {} on {}", ::getpid(), host));
    if (!n.exec_params1("SELECT pg_try_advisory_lock($1)", kAdvisoryLock)[0].as<bool>()) {
      const pqxx::result who = n.exec_params(
          "SELECT a.application_name, COALESCE(host(a.client_addr), 'a local socket') FROM "
          "pg_locks l JOIN pg_stat_activity a ON a.pid = l.pid WHERE l.locktype = 'advisory' AND "
          "l.granted AND l.objsubid = 1 AND ((l.classid::bigint << 32) | l.objid::bigint) = $1",
          kAdvisoryLock);
      const std::string holder_name =
          who.empty() ? std::string("a process that just released it")
                      : fmt::format("{}, connected from {}", who[0][0].as<std::string>(),
                                    who[0][1].as<std::string>());
      return absl::FailedPreconditionError(fmt::format(
          "store '{}' is in use by another ferretd ({}); stop that one, or give this one "
          "another database",
          holder->dbname(), holder_name));
    }
    n.exec(kSchema);
  } catch (const std::exception& e) {
    return absl::UnavailableError(fmt::format("cannot open store: {}", e.what()));
  }
  return std::unique_ptr<PostgresSessionStore>(
      new PostgresSessionStore(std::make_unique<Pool>(url, std::move(holder), connections)));
}

PostgresSessionStore::PostgresSessionStore(std::unique_ptr<Pool> pool) : pool_(std::move(pool)) {}
PostgresSessionStore::~PostgresSessionStore() = default;

absl::Status PostgresSessionStore::CreateSession(const StoredSession& session) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    if (!w.exec_params("SELECT 1 FROM sessions WHERE id = $1", session.id).empty()) {
      return absl::AlreadyExistsError(fmt::format("session {} exists", session.id));
    }
    WriteSession(w, session, true);
    w.commit();
    return absl::OkStatus();
  });
}

absl::Status PostgresSessionStore::CommitStep(const StoredSession& session, const StoredStep& step,
                                              std::optional<std::string_view> snapshot) {
  const bool completes = !snapshot && step.redo.empty();
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    WriteSession(w, session, false);
    if (completes) {
      const pqxx::result r = w.exec_params(
          "UPDATE steps SET completed_at = $3, observation = $4, action = $5, reward = $6, "
          "planning_seconds = $7, queue_seconds = $8, reply = $9 WHERE session_id = $1 AND "
          "sequence = $2",
          session.id, Signed(step.sequence), step.completed_at, step.observation, step.action,
          step.reward, step.planning_seconds, step.queue_seconds, Bytes(step.reply));
      if (r.affected_rows() == 0) {
        return absl::InvalidArgumentError(
            "a step committed without a snapshot needs its redo record (the step is not stored)");
      }
    } else {
      w.exec_params(
          "INSERT INTO steps (session_id, sequence, completed_at, observation, action, reward, "
          "planning_seconds, queue_seconds, reply, redo) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, "
          "$9, $10) ON CONFLICT (session_id, sequence) DO UPDATE SET completed_at = "
          "excluded.completed_at, observation = excluded.observation, action = excluded.action, "
          "reward = excluded.reward, planning_seconds = excluded.planning_seconds, queue_seconds "
          "= excluded.queue_seconds, reply = excluded.reply, redo = excluded.redo",
          session.id, Signed(step.sequence), step.completed_at, step.observation, step.action,
          step.reward, step.planning_seconds, step.queue_seconds, Bytes(step.reply),
          Bytes(step.redo));
    }
    if (snapshot) WriteSnapshot(w, session.id, step.sequence, *snapshot);
    w.commit();
    return absl::OkStatus();
  });
}

absl::Status PostgresSessionStore::SaveFrame(const std::string& id, std::uint64_t sequence,
                                             std::string_view frame) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    w.exec_params(
        "INSERT INTO step_frames (session_id, sequence, frame) VALUES ($1, $2, $3) ON CONFLICT "
        "(session_id, sequence) DO UPDATE SET frame = excluded.frame",
        id, Signed(sequence), Bytes(frame));
    w.commit();
    return absl::OkStatus();
  });
}

absl::Status PostgresSessionStore::SaveSnapshot(const std::string& id, std::uint64_t sequence,
                                                std::string_view snapshot) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    WriteSnapshot(w, id, sequence, snapshot);
    w.commit();
    return absl::OkStatus();
  });
}

absl::Status PostgresSessionStore::UpdateSession(const StoredSession& session) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    WriteSession(w, session, false);
    w.commit();
    return absl::OkStatus();
  });
}

absl::StatusOr<std::vector<StoredSession>> PostgresSessionStore::LoadSessions() {
  std::vector<StoredSession> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    for (const pqxx::row& r :
         t.exec(fmt::format("SELECT {} FROM sessions ORDER BY created_at, id", kSessionColumns))) {
      out.push_back(ReadSession(r));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return out;
}

absl::StatusOr<std::optional<StoredSnapshot>> PostgresSessionStore::LoadSnapshot(
    const std::string& id) {
  std::optional<StoredSnapshot> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    const pqxx::result r =
        t.exec_params("SELECT sequence, bytes FROM snapshots WHERE session_id = $1", id);
    if (!r.empty()) out = StoredSnapshot{Unsigned(r[0][0]), Bytes(r[0][1])};
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return out;
}

absl::StatusOr<std::vector<StoredStep>> PostgresSessionStore::LoadStepsAfter(
    const std::string& id, std::uint64_t sequence) {
  std::vector<StoredStep> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    const pqxx::result r = t.exec_params(
        fmt::format("SELECT {}, COALESCE(f.frame, '') FROM steps s LEFT JOIN step_frames f ON "
                    "f.session_id = s.session_id AND f.sequence = s.sequence WHERE s.session_id = "
                    "$1 AND s.sequence > $2 ORDER BY s.sequence",
                    kStepColumns),
        id, Signed(sequence));
    for (const pqxx::row& row : r) {
      StoredStep step = ReadStep(row);
      step.frame = Bytes(row[9]);
      out.push_back(std::move(step));
    }
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return out;
}

absl::StatusOr<std::optional<StoredStep>> PostgresSessionStore::LoadLastStep(
    const std::string& id) {
  std::optional<StoredStep> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    const pqxx::result r = t.exec_params(
        fmt::format("SELECT {} FROM steps s WHERE s.session_id = $1 ORDER BY s.sequence DESC "
                    "LIMIT 1",
                    kStepColumns),
        id);
    if (!r.empty()) out = ReadStep(r[0]);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  return out;
}

absl::Status PostgresSessionStore::DropSnapshot(const std::string& id) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    pool_->Fence(w);
    w.exec_params("DELETE FROM snapshots WHERE session_id = $1", id);
    w.exec_params("DELETE FROM step_frames WHERE session_id = $1", id);
    w.commit();
    return absl::OkStatus();
  });
}

}  // namespace ferret::server

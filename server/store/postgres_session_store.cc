#include "server/store/postgres_session_store.h"

#include <unistd.h>

#include <chrono>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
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
  restoring INTEGER NOT NULL DEFAULT 0,
  failure TEXT NOT NULL DEFAULT ''
);
-- A repeated CreateSession finds the session its request id made (FindRequest).
CREATE INDEX IF NOT EXISTS sessions_by_request ON sessions (owner, request_id);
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

// Replicas (postgres_session_store.h): who holds each session, at which epoch, until when
// (database time, Unix seconds). Added to a store created before replicas existed.
constexpr const char* kReplicaColumns = R"sql(
ALTER TABLE sessions ADD COLUMN IF NOT EXISTS holder TEXT NOT NULL DEFAULT '';
ALTER TABLE sessions ADD COLUMN IF NOT EXISTS epoch BIGINT NOT NULL DEFAULT 0;
ALTER TABLE sessions ADD COLUMN IF NOT EXISTS lease_until DOUBLE PRECISION NOT NULL DEFAULT 0;
)sql";
// `restoring` counts interrupted restores; a store created when it was a flag holds BOOLEAN.
constexpr const char* kRestoringCount = R"sql(
DO $$
BEGIN
  IF (SELECT data_type FROM information_schema.columns WHERE table_schema = current_schema()
      AND table_name = 'sessions' AND column_name = 'restoring') = 'boolean' THEN
    ALTER TABLE sessions ALTER COLUMN restoring DROP DEFAULT;
    ALTER TABLE sessions ALTER COLUMN restoring TYPE INTEGER
      USING (CASE WHEN restoring THEN 1 ELSE 0 END);
    ALTER TABLE sessions ALTER COLUMN restoring SET DEFAULT 0;
  END IF;
END $$;
)sql";
// Held by the transaction that creates the schema, so that replicas starting together do not
// race on CREATE TABLE.
constexpr std::int64_t kSchemaLock = 0x6665727265747363;  // "ferretsc"
constexpr const char* kNow = "extract(epoch from clock_timestamp())";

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
  s.restore_attempts = static_cast<std::uint32_t>(r[13].as<std::int64_t>());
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
  if (insert) {
    w.exec_params(fmt::format("INSERT INTO sessions ({}) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, "
                              "$9, $10, $11, $12, $13, $14, $15)",
                              kSessionColumns),
                  s.id, s.owner, s.request_id, Bytes(s.config), Signed(s.seed), s.state, s.outcome,
                  s.created_at, s.updated_at, Signed(s.next_sequence),
                  static_cast<std::int64_t>(s.steps), Signed(s.next_action_id),
                  Bytes(s.pending_override), static_cast<std::int64_t>(s.restore_attempts),
                  s.failure);
    return;
  }
  // The configuration stays as CreateSession wrote it (session_store.h).
  w.exec_params(
      "UPDATE sessions SET owner = $2, request_id = $3, seed = $4, state = $5, outcome = $6, "
      "created_at = $7, updated_at = $8, next_sequence = $9, steps = $10, next_action_id = $11, "
      "pending_override = $12, restoring = $13, failure = $14 WHERE id = $1",
      s.id, s.owner, s.request_id, Signed(s.seed), s.state, s.outcome, s.created_at, s.updated_at,
      Signed(s.next_sequence), static_cast<std::int64_t>(s.steps), Signed(s.next_action_id),
      Bytes(s.pending_override), static_cast<std::int64_t>(s.restore_attempts), s.failure);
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
  // The lock is released before the connection closes: the server ends a closed connection's
  // backend (and its locks) a moment later, and a replica asking in between would see this
  // store's sessions as still held. Waited for a second at most: a server that stopped
  // answering must not hold up the exit (it releases the lock once it notices the close).
  ~Pool() {
    auto released = std::make_shared<std::promise<void>>();
    std::future<void> done = released->get_future();
    std::thread([holder = std::move(lock_holder_), released]() mutable {
      try {
        pqxx::nontransaction n(*holder);
        n.exec("SELECT pg_advisory_unlock_all()");
      } catch (const std::exception&) {
        // Broken: the server ends the backend, and its locks, by itself.
      }
      holder.reset();
      released->set_value();
    }).detach();
    if (done.wait_for(std::chrono::seconds(1)) != std::future_status::ready) {
      spdlog::warn(
          "store: the server did not answer the lock's release within 1 s; it ends "
          "with the connection");
    }
  }
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  // Inside a writing transaction: the backend holding the store's lock is still there, so no
  // other ferretd can have taken the store (a server restart ends it, and the store is
  // refused from then on).
  void FenceStore(pqxx::transaction_base& w) const {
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
  std::unique_ptr<pqxx::connection> lock_holder_;  // not used after Open: it holds the lock
  absl::Mutex mu_;
  // Free slots; null: not opened yet, or dropped after it broke.
  std::vector<std::unique_ptr<pqxx::connection>> free_ ABSL_GUARDED_BY(mu_);
};

absl::Status PostgresReplica::Validate() const {
  if (id.size() > 128) return absl::InvalidArgumentError("replica id is longer than 128 bytes");
  if (!(lease_seconds > 0.0 && lease_seconds <= 3600.0)) {
    return absl::InvalidArgumentError(
        fmt::format("lease_seconds = {}, must be in (0, 3600]", lease_seconds));
  }
  return absl::OkStatus();
}

std::int64_t PostgresSessionStore::ReplicaLockKey(const std::string& id) {
  // FNV-1a, 64 bits, over a prefix and the id.
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : "ferret replica " + id) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return static_cast<std::int64_t>(h);
}

absl::StatusOr<std::unique_ptr<PostgresSessionStore>> PostgresSessionStore::Open(
    const std::string& url, int connections, PostgresReplica replica) {
  if (connections < 1) {
    return absl::InvalidArgumentError(
        fmt::format("a PostgreSQL store needs at least one connection, not {}", connections));
  }
  if (absl::Status s = replica.Validate(); !s.ok()) return s;
  const bool shared = !replica.id.empty();
  const std::int64_t key = shared ? ReplicaLockKey(replica.id) : kAdvisoryLock;
  std::unique_ptr<pqxx::connection> holder;
  try {
    holder = std::make_unique<pqxx::connection>(url);
    {
      pqxx::nontransaction n(*holder);
      // Named, so that a refused ferretd can say which one holds the store.
      char host[256] = {};
      (void)::gethostname(host, sizeof(host) - 1);
      n.exec_params(
          "SELECT set_config('application_name', $1, false)",
          shared ? fmt::format("ferretd replica {} (pid {} on {})", replica.id, ::getpid(), host)
                 : fmt::format("ferretd pid {} on {}", ::getpid(), host));
      if (!n.exec_params1("SELECT pg_try_advisory_lock($1)", key)[0].as<bool>()) {
        const pqxx::result who = n.exec_params(
            "SELECT a.application_name, COALESCE(host(a.client_addr), 'a local socket') FROM "
            "pg_locks l JOIN pg_stat_activity a ON a.pid = l.pid WHERE l.locktype = 'advisory' AND "
            "l.granted AND l.objsubid = 1 AND ((l.classid::bigint << 32) | l.objid::bigint) = $1",
            key);
        const std::string holder_name =
            who.empty() ? std::string("a process that just released it")
                        : fmt::format("{}, connected from {}", who[0][0].as<std::string>(),
                                      who[0][1].as<std::string>());
        if (shared) {
          return absl::FailedPreconditionError(fmt::format(
              "replica id '{}' of store '{}' is in use by another ferretd ({}); give each "
              "replica its own id",
              replica.id, holder->dbname(), holder_name));
        }
        return absl::FailedPreconditionError(fmt::format(
            "store '{}' is in use by another ferretd ({}); stop that one, or give this one "
            "another database, or run them as replicas (--replica-id)",
            holder->dbname(), holder_name));
      }
    }
    {
      pqxx::work schema(*holder);
      schema.exec_params("SELECT pg_advisory_xact_lock($1)", kSchemaLock);
      schema.exec(kSchema);
      schema.exec(kReplicaColumns);
      schema.exec(kRestoringCount);
      schema.commit();
    }
    if (!shared) {
      // A replica may hold sessions of this store: one ferretd alone must not write beside it.
      pqxx::read_transaction t(*holder);
      const pqxx::result r = t.exec(fmt::format(
          "SELECT holder, lease_until - {} FROM sessions WHERE holder <> '' ORDER BY 2 DESC "
          "LIMIT 1",
          kNow));
      if (!r.empty() && r[0][1].as<double>() > 0.0) {
        return absl::FailedPreconditionError(fmt::format(
            "store '{}' is shared by replicas (replica '{}' holds a session for {:.1f} s more); "
            "run this ferretd as a replica too (--replica-id)",
            holder->dbname(), r[0][0].as<std::string>(), r[0][1].as<double>()));
      }
    }
  } catch (const std::exception& e) {
    return absl::UnavailableError(fmt::format("cannot open store: {}", e.what()));
  }
  return std::unique_ptr<PostgresSessionStore>(new PostgresSessionStore(
      std::make_unique<Pool>(url, std::move(holder), connections), std::move(replica)));
}

PostgresSessionStore::PostgresSessionStore(std::unique_ptr<Pool> pool, PostgresReplica replica)
    : replica_(std::move(replica)), pool_(std::move(pool)) {
  if (shared()) {
    leases_ = std::make_unique<HeldSessions>(replica_.lease_seconds, [this] { Renew(); });
  }
}
PostgresSessionStore::~PostgresSessionStore() = default;

void PostgresSessionStore::Fence(pqxx::transaction_base& w, const std::string& id) {
  if (!shared()) {
    pool_->FenceStore(w);
    return;
  }
  const std::optional<std::int64_t> mine = leases_->Use(id);
  const pqxx::result r =
      w.exec_params("SELECT holder, epoch FROM sessions WHERE id = $1 FOR UPDATE", id);
  if (mine && !r.empty() && r[0][0].as<std::string>() == replica_.id &&
      r[0][1].as<std::int64_t>() == *mine) {
    return;
  }
  if (mine) leases_->Drop(id, mine);
  const std::string now_held =
      r.empty() || r[0][0].as<std::string>().empty()
          ? std::string()
          : fmt::format(" (replica '{}' holds it at epoch {})", r[0][0].as<std::string>(),
                        r[0][1].as<std::int64_t>());
  throw std::runtime_error(fmt::format(
      "session {} is no longer held by replica '{}'{}: nothing was written; resend, the "
      "replica that holds it answers",
      id, replica_.id, now_held));
}

absl::Status PostgresSessionStore::CreateSession(const StoredSession& session) {
  absl::Status status = pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    if (!shared()) pool_->FenceStore(w);
    if (!w.exec_params("SELECT 1 FROM sessions WHERE id = $1", session.id).empty()) {
      return absl::AlreadyExistsError(fmt::format("session {} exists", session.id));
    }
    WriteSession(w, session, true);
    if (shared()) {
      w.exec_params(fmt::format("UPDATE sessions SET holder = $2, epoch = 1, lease_until = {} + "
                                "$3 WHERE id = $1",
                                kNow),
                    session.id, replica_.id, replica_.lease_seconds);
    }
    w.commit();
    return absl::OkStatus();
  });
  if (status.ok() && shared()) leases_->Hold(session.id, 1);
  return status;
}

absl::StatusOr<StoredSession> PostgresSessionStore::Acquire(const std::string& id) {
  if (!shared()) return SessionStore::Acquire(id);
  StoredSession row;
  std::int64_t epoch = 0;
  absl::Status status = pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    const pqxx::result r = w.exec_params(
        fmt::format("SELECT holder, lease_until - {} FROM sessions WHERE id = $1 FOR UPDATE", kNow),
        id);
    if (r.empty()) return absl::NotFoundError(fmt::format("no session '{}'", id.substr(0, 64)));
    const std::string holder = r[0][0].as<std::string>();
    const double lease_left = r[0][1].as<double>();
    if (!holder.empty() && holder != replica_.id && lease_left > 0.0) {
      // The holder's lock lives as long as its process's connection (looked at, not taken: a
      // restarting holder must find it free).
      const bool gone =
          w.exec_params(
               "SELECT 1 FROM pg_locks WHERE locktype = 'advisory' AND granted AND objsubid = 1 "
               "AND ((classid::bigint << 32) | objid::bigint) = $1",
               ReplicaLockKey(holder))
              .empty();
      if (!gone) {
        return absl::UnavailableError(
            fmt::format("session {} is held by replica '{}' (its lease runs {:.1f} s more); "
                        "resend: it is taken over when that replica is gone or its lease ends",
                        id, holder, lease_left));
      }
    }
    epoch = w.exec_params1(fmt::format("UPDATE sessions SET holder = $2, epoch = epoch + 1, "
                                       "lease_until = {} + $3 WHERE id = $1 RETURNING epoch",
                                       kNow),
                           id, replica_.id, replica_.lease_seconds)[0]
                .as<std::int64_t>();
    row = ReadSession(
        w.exec_params1(fmt::format("SELECT {} FROM sessions WHERE id = $1", kSessionColumns), id));
    w.commit();
    if (!holder.empty() && holder != replica_.id) {
      spdlog::info("session {} taken over from replica '{}' ({}), epoch {}", id, holder,
                   lease_left > 0.0 ? "gone" : "lease ended", epoch);
    }
    return absl::OkStatus();
  });
  if (!status.ok()) return status;
  leases_->Hold(id, epoch);
  return row;
}

bool PostgresSessionStore::Holds(const std::string& id) const {
  return !shared() || leases_->Use(id).has_value();
}

void PostgresSessionStore::Release(const std::string& id) {
  if (!shared()) return;
  const std::optional<std::int64_t> mine = leases_->Use(id);
  if (!mine) return;
  leases_->Drop(id, mine);
  const absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    w.exec_params(
        "UPDATE sessions SET holder = '', lease_until = 0 WHERE id = $1 AND holder = $2 AND "
        "epoch = $3",
        id, replica_.id, *mine);
    w.commit();
    return absl::OkStatus();
  });
  // Not released: it is free anyway once its lease ends.
  if (!s.ok()) spdlog::warn("session {} not released: {}", id, std::string(s.message()));
}

namespace {

// A text[] literal of `ids`, each quoted.
std::string TextArray(const std::vector<std::string>& ids) {
  std::string out = "{";
  for (const std::string& id : ids) {
    if (out.size() > 1) out += ',';
    out += '"';
    for (const char ch : id) {
      if (ch == '"' || ch == '\\') out += '\\';
      out += ch;
    }
    out += '"';
  }
  return out + "}";
}

}  // namespace

void PostgresSessionStore::Renew() {
  std::vector<std::string> in_use;
  const std::map<std::string, std::int64_t> held = leases_->Held(&in_use);
  if (held.empty()) return;
  std::vector<std::string> all;
  all.reserve(held.size());
  for (const auto& [id, epoch] : held) all.push_back(id);
  std::set<std::pair<std::string, std::int64_t>> ours;
  const absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    if (!in_use.empty()) {
      w.exec_params(fmt::format("UPDATE sessions SET lease_until = {} + $3 WHERE holder = $1 AND "
                                "id = ANY($2::text[])",
                                kNow),
                    replica_.id, TextArray(in_use), replica_.lease_seconds);
    }
    // Every held one, renewed or not, so that a session taken over is known here soon (a
    // paused replica that resumes learns it within a third of a lease).
    const pqxx::result r =
        w.exec_params("SELECT id, epoch FROM sessions WHERE holder = $1 AND id = ANY($2::text[])",
                      replica_.id, TextArray(all));
    w.commit();
    for (const pqxx::row& row : r)
      ours.emplace(row[0].as<std::string>(), row[1].as<std::int64_t>());
    return absl::OkStatus();
  });
  if (!s.ok()) {
    // The fence keeps the sessions safe meanwhile; the next renewal tries again.
    spdlog::warn("leases not renewed: {}", std::string(s.message()));
    return;
  }
  for (const auto& [id, epoch] : held) {
    if (ours.count({id, epoch}) > 0) continue;
    leases_->Drop(id, epoch);
    spdlog::warn("session {} was taken over by another replica: this one serves it no more", id);
  }
}

absl::Status PostgresSessionStore::CommitStep(const StoredSession& session, const StoredStep& step,
                                              std::optional<std::string_view> snapshot) {
  const bool completes = !snapshot && step.redo.empty();
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    Fence(w, session.id);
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
    Fence(w, id);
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
    Fence(w, id);
    WriteSnapshot(w, id, sequence, snapshot);
    w.commit();
    return absl::OkStatus();
  });
}

absl::Status PostgresSessionStore::UpdateSession(const StoredSession& session) {
  return pool_->Run([&](pqxx::connection& c) {
    pqxx::work w(c);
    Fence(w, session.id);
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

absl::StatusOr<StoredSession> PostgresSessionStore::LoadSession(const std::string& id) {
  std::optional<StoredSession> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    const pqxx::result r =
        t.exec_params(fmt::format("SELECT {} FROM sessions WHERE id = $1", kSessionColumns), id);
    if (!r.empty()) out = ReadSession(r[0]);
    return absl::OkStatus();
  });
  if (!s.ok()) return s;
  if (!out) return absl::NotFoundError(fmt::format("no session '{}'", id.substr(0, 64)));
  return *std::move(out);
}

absl::StatusOr<std::optional<StoredSession>> PostgresSessionStore::FindRequest(
    const std::string& owner, const std::string& request_id) {
  std::optional<StoredSession> out;
  absl::Status s = pool_->Run([&](pqxx::connection& c) {
    pqxx::read_transaction t(c);
    const pqxx::result r = t.exec_params(
        fmt::format("SELECT {} FROM sessions WHERE owner = $1 AND request_id = $2 LIMIT 1",
                    kSessionColumns),
        owner, request_id);
    out.reset();
    if (!r.empty()) out = ReadSession(r[0]);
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
    Fence(w, id);
    w.exec_params("DELETE FROM snapshots WHERE session_id = $1", id);
    w.exec_params("DELETE FROM step_frames WHERE session_id = $1", id);
    w.commit();
    return absl::OkStatus();
  });
}

}  // namespace ferret::server

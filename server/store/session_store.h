// SessionStore: where ferretd keeps what it must not lose: each session's configuration and
// life-cycle row, its step log, and snapshots of the domain session. A step is durable when
// its row is: either it carries a snapshot, or it carries a redo record (what re-executing it
// exactly needs) and the snapshot of a step before it stays until a newer one is saved. The
// session is then the last snapshot plus the redo of the steps after it. The interface is what a
// shared backend (for several replicas) would implement; SqliteSessionStore is the embedded
// default.
//
// Thread-safety: implementations are safe to call from several threads at once.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace ferret::server {

// One session's row. `config` is a serialized, completed ferret.v1.SessionConfig, written by
// CreateSession only: CommitStep and UpdateSession keep the stored one whatever the row they
// are given holds (a sensor session's is ~80 kB with its target images, and a step writes
// its row twice). State and outcome hold the ferret.v1 enum numbers.
struct StoredSession {
  std::string id;
  std::string owner;
  std::string request_id;
  std::string config;
  std::uint64_t seed = 0;
  int state = 0;
  int outcome = 0;
  double created_at = 0.0;  // Unix seconds
  double updated_at = 0.0;
  std::uint64_t next_sequence = 1;
  std::uint32_t steps = 0;
  std::uint64_t next_action_id = 1;
  std::string pending_override;  // serialized ferret.v1.Action, "" when none
  // Restores begun and not finished: a restore counts itself before it re-executes the
  // session's steps and clears the count once done. A count left means servers stopped inside
  // a restore (a crash in re-executing, or a replica killed or paused while taking it over);
  // after ServerSession::kRestoreAttempts of them the session is failed instead of tried again.
  std::uint32_t restore_attempts = 0;
  // Why the session could not be restored ("" when it was): it is SESSION_STATE_FAILED.
  std::string failure;
};

// One completed step. `reply` is the serialized ferret.v1.StepReply that was returned.
struct StoredStep {
  std::uint64_t sequence = 0;
  double completed_at = 0.0;  // Unix seconds
  std::string observation;    // a one-line summary, for people reading the log
  std::string action;         // the action's name, e.g. "move_base front"
  double reward = 0.0;        // the model's reward for the action (R_min, or R_max on a declare)
  double planning_seconds = 0.0;
  double queue_seconds = 0.0;
  std::string reply;
  // What re-executing the step needs (server/session/redo_record.h); empty when the step was
  // committed with its snapshot, or once a snapshot covers it.
  std::string redo;
  // The step's frame as SaveFrame stored it ("" for none); filled by LoadStepsAfter only.
  std::string frame;
};

// A snapshot as stored (see snapshot_codec.h) and the last step it contains.
struct StoredSnapshot {
  std::uint64_t sequence = 0;
  std::string bytes;
};

class SessionStore {
 public:
  virtual ~SessionStore() = default;

  // ALREADY_EXISTS when the id is taken.
  virtual absl::Status CreateSession(const StoredSession& session) = 0;
  // In one transaction: the session's row, the step and, when given, the snapshot after it,
  // which replaces the last. Without a snapshot the step must carry its redo record, or have
  // been stored with one before: a step with an empty redo record and no snapshot completes
  // that stored step (action, reply, timings) and keeps its record (INVALID_ARGUMENT when the
  // step is not stored). When it returns OK everything given is durable.
  virtual absl::Status CommitStep(const StoredSession& session, const StoredStep& step,
                                  std::optional<std::string_view> snapshot) = 0;
  // The observation of step `sequence`, stored apart from its redo record and before the step
  // commits: a sensor frame (megabytes) is written while perception and the search run, and
  // the record written with the step refers to it. A frame whose step never commits is
  // replaced by the next frame of that sequence, or dropped with the snapshots below.
  virtual absl::Status SaveFrame(const std::string& id, std::uint64_t sequence,
                                 std::string_view frame) = 0;
  // A snapshot taken after step `sequence` (in the background, after that step's commit). It
  // replaces the stored one only when that one is older; OK either way. Snapshots (here and in
  // CommitStep) drop the redo records and frames of the steps they cover: a restore never
  // reads them.
  virtual absl::Status SaveSnapshot(const std::string& id, std::uint64_t sequence,
                                    std::string_view snapshot) = 0;
  // The row only (pause, resume, close, override).
  virtual absl::Status UpdateSession(const StoredSession& session) = 0;

  // Every session, oldest first.
  virtual absl::StatusOr<std::vector<StoredSession>> LoadSessions() = 0;
  // Session `id`'s row; NOT_FOUND when there is none. (This default reads every row; the
  // stores read the one.)
  virtual absl::StatusOr<StoredSession> LoadSession(const std::string& id);
  // The row of the session `owner` created with `request_id` (CreateSessionRequest's, not
  // empty), nullopt when there is none. (This default reads every row; the stores look it up
  // in an index.)
  virtual absl::StatusOr<std::optional<StoredSession>> FindRequest(const std::string& owner,
                                                                   const std::string& request_id);
  // The latest snapshot; nullopt before the first one.
  virtual absl::StatusOr<std::optional<StoredSnapshot>> LoadSnapshot(const std::string& id) = 0;
  // The steps after `sequence`, in order (the ones to redo on top of a snapshot).
  virtual absl::StatusOr<std::vector<StoredStep>> LoadStepsAfter(const std::string& id,
                                                                 std::uint64_t sequence) = 0;
  // The last completed step (its reply is what a resent observation gets); nullopt before the
  // first. The whole step log is in the store for people and tools to read (table `steps`).
  virtual absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) = 0;
  // Drops the snapshot and frames of a closed session (its rows and step log stay).
  virtual absl::Status DropSnapshot(const std::string& id) = 0;
  // Housekeeping that must stay off the path of a step's answer (the SQLite store checkpoints
  // its write-ahead log); called from a background thread after steps.
  virtual void Maintain() {}

  // Shared stores: several ferretd replicas on one store, each session held by one of them
  // (a lease renewed while it serves, and an epoch that every write of the session is checked
  // against, so that a replica that lost the session can never commit for it again). The
  // embedded store is not shared: its one ferretd holds every session.
  virtual bool shared() const { return false; }
  // Takes session `id` over for this replica: when no replica holds it, its lease has run
  // out, or its holder is gone, the epoch goes up and the row to restore from is returned.
  // NOT_FOUND for no such session; UNAVAILABLE naming the holder while another live replica's
  // lease runs (the caller retries, or its client resends).
  virtual absl::StatusOr<StoredSession> Acquire(const std::string& id) {
    return absl::UnimplementedError("session " + id +
                                    ": this store is not shared between replicas");
  }
  // Whether this replica still holds `id` (true for every session of a store that is not
  // shared). False once another replica took it over.
  virtual bool Holds(const std::string& id) const {
    (void)id;
    return true;
  }
  // Gives `id` up: any replica may take it over at once.
  virtual void Release(const std::string& id) { (void)id; }
};

}  // namespace ferret::server

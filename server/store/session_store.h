// SessionStore: where ferretd keeps what it must not lose: each session's configuration and
// life-cycle row, its step log, and a snapshot of the domain session after every completed
// step. The interface is what a shared backend (for several replicas) would implement;
// SqliteSessionStore is the embedded default.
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

// One session's row. `config` is a serialized, completed ferret.v1.SessionConfig; state and
// outcome hold the ferret.v1 enum numbers.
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
};

class SessionStore {
 public:
  virtual ~SessionStore() = default;

  // ALREADY_EXISTS when the id is taken.
  virtual absl::Status CreateSession(const StoredSession& session) = 0;
  // In one transaction: the session's row, the step and the snapshot that replaces the last.
  // When it returns OK all three are durable.
  virtual absl::Status CommitStep(const StoredSession& session, const StoredStep& step,
                                  std::string_view snapshot) = 0;
  // The row only (pause, resume, close, override).
  virtual absl::Status UpdateSession(const StoredSession& session) = 0;

  // Every session, oldest first.
  virtual absl::StatusOr<std::vector<StoredSession>> LoadSessions() = 0;
  // The latest snapshot (as stored, see snapshot_codec.h); nullopt before the first step.
  virtual absl::StatusOr<std::optional<std::string>> LoadSnapshot(const std::string& id) = 0;
  // The last completed step (its reply is what a resent observation gets); nullopt before the
  // first. The whole step log is in the store for people and tools to read (table `steps`).
  virtual absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) = 0;
  // Drops the snapshot of a closed session (its rows and step log stay).
  virtual absl::Status DropSnapshot(const std::string& id) = 0;
};

}  // namespace ferret::server

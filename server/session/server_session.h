// ServerSession: one session as ferretd holds it: the domain SearchSession plus
// what the wire API adds around it: the life cycle (waiting, planning, paused,
// done, closed), sequence numbers with replay of the last answer, the
// operator's override, the persisted rows, a cached belief for readers, and the
// event feed of WatchSession.
//
// Every completed step is committed to the store before its reply is returned;
// when the commit fails the domain session is rolled back to what the store
// holds and the step fails with UNAVAILABLE, so that memory never runs ahead of
// the store. A step commits either with its snapshot or, when it can be
// re-executed exactly (measurement observations, one search thread, less than
// StepContext::redo_limit_seconds of planning since the last snapshot), with a
// redo record only (redo_record.h): a few kilobytes instead of a snapshot of
// every recorded history, which at 50 ms budgets is most of a step's overhead.
// The snapshot then follows off the reply's path (Checkpoint, run by the
// server's Checkpointer), and a restore re-executes the steps after the last
// snapshot.
//
// The commitment: with a StoreWriter, such a step does not wait for its search
// to end to store the redo record. StepContext::commit_lead_seconds (or what
// StepContext::commit_lead says) before the deadline (at once for a budget in
// simulations only) the search's count is fixed (StopCondition::SetCommitment)
// and the record, with the row counting the step, is written while the search
// runs to that count; the reply waits for the write, which has usually finished
// by then, so the fsync is off the reply's path. The complete step row (action,
// reply, timings) is written after the reply; a restore that finds a step
// without it re-executes the step anyway and rebuilds the row and, for the last
// step, the reply a resent sequence number gets. Every write of the session row
// writes the row as it is then (row_write_mu_), so the order of those writes
// does not matter.
//
// Thread-safety: all public methods may be called concurrently. Steps,
// overrides and closes are serialised by a per-session mutex; the domain
// session and perception by a second one, which a measurement step does not
// hold while it waits for a worker (a checkpoint may read the session then);
// readers (Describe, Belief, events) only take a short state lock and never
// wait for planning.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "ferret/v1/service.pb.h"
#include "perception/pipeline.h"
#include "planner/object_search/search_session.h"
#include "server/convert/observation_convert.h"
#include "server/convert/session_config_convert.h"
#include "server/store/session_store.h"
#include "server/work/checkpointer.h"
#include "server/work/commit_lead.h"
#include "server/work/latency_recorder.h"
#include "server/work/planning_pool.h"
#include "server/work/store_writer.h"

namespace ferret::server {

// What a step needs from the server around it. Borrowed pointers outlive the
// call.
struct StepContext {
  PlanningPool *pool = nullptr;
  LatencyRecorder *metrics = nullptr; // optional
  // The call's deadline (system clock, as gRPC reports it); planning ends
  // `deadline_margin` seconds before it.
  std::optional<std::chrono::system_clock::time_point> deadline;
  double deadline_margin = 0.05;
  std::function<bool()> cancelled; // the client went away
  ObservationLimits observation_limits;
  perception::CloudLimits cloud_limits;
  perception::ImageLimits image_limits;
  // Planning seconds a restore may have to re-execute: beyond them a step is
  // committed with its snapshot. 0: every step is.
  double redo_limit_seconds = 2.0;
  // Where a step that is committed with its redo record stores it while its
  // search finishes, `commit_lead_seconds` before the deadline (file comment).
  // Null or 0: after the search.
  StoreWriter *writer = nullptr;
  double commit_lead_seconds = 0.005;
  // When set, the lead follows the store's recent write times instead
  // (commit_lead.h), and each record's time from post to stored is reported to
  // it; commit_lead_seconds still says whether to commit early at all.
  CommitLead *commit_lead = nullptr;
  // Where such a step's complete row is written after the reply (null:
  // `writer`).
  StoreWriter *log_writer = nullptr;
};

// What every session's perception takes from the server's configuration.
struct PerceptionSetup {
  // The semantic detector, used by sessions whose target names one of its
  // classes.
  perception::YoloOptions semantic; // model_path empty: none
};

class ServerSession final : public Checkpointable {
public:
  // A new session from its row (config completed and serialized, seed drawn).
  // The row is written to the store. INVALID_ARGUMENT for a config the domain
  // or perception refuses (a target class the semantic model does not have).
  static absl::StatusOr<std::unique_ptr<ServerSession>>
  Create(StoredSession row, SessionStore *store,
         const PerceptionSetup &setup = {});
  // A session read back from the store: its last snapshot and the steps after
  // it, and its last reply. A closed session comes back without its domain (it
  // can be described, not stepped).
  static absl::StatusOr<std::unique_ptr<ServerSession>>
  Restore(StoredSession row, SessionStore *store,
          const PerceptionSetup &setup = {});
  ~ServerSession() override; // after the store writes it posted
  ServerSession(const ServerSession &) = delete;
  ServerSession &operator=(const ServerSession &) = delete;

  const std::string &id() const { return id_; }
  const std::string &owner() const { return owner_; }
  const std::string &request_id() const { return request_id_; }
  double created_at() const { return created_at_; }
  const v1::SessionConfig &config() const { return config_; }

  v1::Session Describe() const;
  bool closed() const;
  std::uint64_t next_sequence() const;

  // One exchange (service.proto, "Idempotency"): the stored reply, marked
  // replayed, for the last completed sequence; ABORTED for any other sequence
  // but the next; FAILED_PRECONDITION when paused, done or closed; otherwise
  // convert, plan on the pool, commit, reply.
  absl::StatusOr<v1::StepReply> Step(std::uint64_t sequence,
                                     const v1::Observation &observation,
                                     const v1::PlanningBudget &budget,
                                     const StepContext &ctx);

  // The belief after the last step (before the first: the prior), PNG and
  // log-odds on request. `png_scale` pixels per cell side.
  absl::StatusOr<v1::Belief> Belief(bool include_png, bool include_log_odds,
                                    int png_scale = 1) const;

  absl::StatusOr<v1::Session> Pause();
  absl::StatusOr<v1::Session> Resume();
  // Idempotent; drops the domain session and its snapshot, keeps the step log.
  absl::StatusOr<v1::Session> Close();
  // The next reply carries `action` instead of the planner's (service.proto).
  // INVALID_ARGUMENT for an action the session cannot take now (unknown object
  // id, index out of range); FAILED_PRECONDITION when done or closed. Checked
  // again when applied: an override that has become impossible (its object was
  // removed meanwhile) is dropped and the planner's action returned.
  absl::StatusOr<v1::Session> Override(const v1::Action &action);

  // Waits up to `timeout` for events numbered above `after` (events count from
  // 1) and appends them to `out` (when not null); returns the number of the
  // last event. Events older than the last 256 are gone: a watcher that falls
  // that far behind skips them.
  std::uint64_t WaitEvents(std::uint64_t after,
                           std::chrono::milliseconds timeout,
                           std::vector<v1::SessionEvent> *out) const;
  // The first event of a watch: the session as it is.
  v1::SessionEvent SnapshotEvent() const;
  // Wakes every WaitEvents (server shutdown).
  void WakeWatchers() const;

  // Stores the snapshot that steps committed with a redo record deferred: true
  // when stored, false when none was due. With `may_yield` it does nothing
  // (ABORTED) while a step plans or is being committed, gives way to a step,
  // override or close that needs the session meanwhile, and, while the next
  // step is merely queued, waits until the steps to redo hold a quarter of the
  // redo limit's planning time; the next step schedules it again. Without
  // (shutdown), it waits for the session and always stores. Either way it
  // stores only once the session's step rows posted to a StoreWriter are
  // written.
  absl::StatusOr<bool> Checkpoint(bool may_yield) override;

private:
  ServerSession(StoredSession row, v1::SessionConfig config,
                DomainConfig domain, SessionStore *store,
                PerceptionSetup setup);
  v1::Session DescribeLocked() const;
  void PublishLocked(v1::SessionEvent event);
  absl::Status SetState(v1::SessionState state, v1::SessionOutcome outcome);
  absl::Status RollBack();
  // Locks domain_mu_ through `lock`, counted in domain_waiters_ while waiting.
  void LockDomain(std::unique_lock<std::mutex> &lock);
  // A step stored with its redo record only (the commitment) whose complete row
  // was never written, as its re-execution rebuilt it.
  struct RebuiltStep {
    StoredStep row;
    v1::StepReply reply;
    bool done = false;
    v1::SessionOutcome outcome = v1::SESSION_OUTCOME_UNSPECIFIED;
  };
  // Loads the last snapshot and re-executes the steps after it (domain_ and
  // perception_); `incomplete` (optional) gets the re-executed steps whose
  // complete row is missing.
  absl::Status LoadFromStore(std::vector<RebuiltStep> *incomplete = nullptr);
  // Their rows written, and the last one's reply made the last reply (Restore).
  void CompleteRebuiltSteps(const std::vector<RebuiltStep> &rebuilt);
  // The stored form of the perception state and the domain session. With
  // `yield`, stops early (returns nullopt) as soon as yield() is true.
  std::optional<std::string>
  SnapshotBytes(const std::function<bool()> &yield) const;
  void RefreshBeliefLocked();
  // The reply to step `sequence` from the domain step's result (`domain` after
  // it).
  v1::StepReply ReplyFor(const planner::object_search::SearchSession &domain,
                         std::uint64_t sequence, std::uint64_t action_id,
                         const planner::object_search::ActionChoice &choice,
                         bool overridden,
                         const planner::object_search::SessionStep &result,
                         double queue_seconds, double budget_seconds,
                         std::uint64_t budget_simulations) const;
  // The step's reply becomes the last one; readers and watchers see the new
  // belief.
  void FinishStepLocked(const v1::StepReply &reply, std::size_t detected,
                        const planner::object_search::SessionStep &result);
  // Queues the commitment's write on `writer`: step `sequence` with its redo
  // record only, and the row counting it (row_ follows once stored); its time
  // from post to stored goes to `lead` when given.
  std::future<absl::Status>
  PostIntent(std::uint64_t sequence, std::string redo, double queue_seconds,
             StoreWriter &writer, LatencyRecorder *metrics, CommitLead *lead);
  // Queues the write of the complete step row (action, reply, timings) and the
  // row as it is by then, after a step stored by PostIntent.
  void PostCompletion(StoredStep step, StoreWriter &writer,
                      LatencyRecorder *metrics);
  // Both: writes `step` with row_ as it is when the write runs; `counts_step`
  // first advances that row past the step and makes it row_ once stored.
  // Counted in pending_writes_.
  std::future<absl::Status> PostStepWrite(StoredStep step, bool counts_step,
                                          StoreWriter &writer,
                                          LatencyRecorder *metrics,
                                          CommitLead *lead = nullptr);
  void WriteDone();

  const std::string id_;
  const std::string owner_;
  const std::string request_id_;
  const double created_at_;
  const v1::SessionConfig config_;
  const DomainConfig domain_config_;
  SessionStore *const store_;
  const PerceptionSetup perception_setup_;

  std::mutex step_mu_; // serialises Step, Override and Close (held while a step
                       // is queued)
  // Guards domain_, perception_ and uncommitted_: held while they change and
  // while a checkpoint reads them, not while a measurement step waits for a
  // worker.
  std::mutex domain_mu_;
  std::atomic<int> domain_waiters_{
      0}; // waiting for domain_mu_ (a checkpoint yields to them)
  bool uncommitted_ = false; // changed by a step that is not committed yet
  std::unique_ptr<planner::object_search::SearchSession> domain_;
  // Sensor frames: the session's perception (fused map, tracks), persisted with
  // the snapshot.
  std::unique_ptr<perception::Pipeline> perception_;
  bool perception_used_ =
      false; // a sensor frame was processed: its state is snapshotted
  // Steps committed with a redo record after the stored snapshot: (sequence,
  // planning seconds). Guarded by redo_mu_ (a checkpoint stores its snapshot
  // without holding step_mu_).
  mutable std::mutex redo_mu_;
  std::deque<std::pair<std::uint64_t, double>> redo_log_;
  double redo_limit_seconds_ = 2.0; // StepContext's, from the last step
  double RedoSeconds() const;

  // Serialises the writes of the session row, so that each writes row_ as it is
  // then: taken before mu_, held while the store writes (mu_ is not: readers
  // and steps go on).
  std::mutex row_write_mu_;

  mutable std::mutex mu_; // guards everything below
  mutable std::condition_variable events_cv_;
  std::condition_variable writes_cv_;
  int pending_writes_ = 0; // posted to a StoreWriter, not yet run
  StoredSession row_;
  bool planning_ = false;
  std::optional<v1::StepReply> last_reply_;
  v1::Action last_action_;
  v1::Belief belief_;
  std::deque<v1::SessionEvent> events_;
  std::uint64_t last_event_ = 0;
};

} // namespace ferret::server

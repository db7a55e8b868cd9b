// ServerSession: one session as ferretd holds it: the domain SearchSession plus what the wire
// API adds around it: the life cycle (waiting, planning, paused, done, closed), sequence
// numbers with replay of the last answer, the operator's override, the persisted rows, a
// cached belief for readers, and the event feed of WatchSession.
//
// Every completed step is committed to the store before its reply is returned; when the
// commit fails the domain session is rolled back to what the store holds and the step fails
// with UNAVAILABLE, so that memory never runs ahead of the store. A step commits either with
// its snapshot or, when it can be re-executed exactly (one search thread, less than
// StepContext::redo_limit_seconds of planning and perception since the last snapshot), with a
// redo record only (redo_record.h): the observation as received (a few kilobytes of
// measurements, or a sensor frame packed to about half its size beside the search) instead of
// a snapshot of every recorded history and the fused map, which at 50 ms budgets is most of a
// step's overhead. The snapshot then follows off the reply's path (Checkpoint, run by the
// server's Checkpointer), and a restore re-executes the steps after the last snapshot, sensor
// frames through perception again.
//
// The commitment: with a StoreWriter, such a step does not wait for its search to end to store
// the redo record. StepContext::commit_lead_seconds (or what StepContext::commit_lead says)
// before the deadline (at once for a budget in simulations only) the search's count is fixed
// (StopCondition::SetCommitment) and the record, with the row counting the step, is written
// while the search runs to that count; the reply waits for the write, which has usually
// finished by then, so the fsync is off the reply's path. The complete step row (action,
// reply, timings) is written after the reply; a restore that finds a step without it
// re-executes the step anyway and rebuilds the row and, for the last step, the reply a resent
// sequence number gets. Every write of the session row writes the row as it is then
// (row_write_mu_), so the order of those writes does not matter.
//
// Where the parts live: life cycle and readers here (server_session.cc); Step as its phases,
// admit, perceive, plan, override, commit, publish (session_step.cc); the commit protocol, the
// redo record or snapshot with the session row and the store jobs (step_commit.cc); recovery,
// snapshot, restore and checkpoint (session_recovery.cc); with small helpers of their own files
// (event_feed.h, redo_log.h, session_snapshot.h, session_perception.h, step_override.h).
//
// Thread-safety: all public methods may be called concurrently. Steps, overrides and closes
// are serialised by step_mu_; the domain session and perception are guarded by domain_mu_,
// which a measurement step does not hold while it waits for a worker (a checkpoint may read
// the session then); readers (Describe, Belief, events) only take mu_ briefly and never wait
// for planning. Locks are taken in the order step_mu_, domain_mu_, row_write_mu_, mu_.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "ferret/v1/service.pb.h"
#include "perception/pipeline.h"
#include "planner/object_search/search_session.h"
#include "server/convert/budget_convert.h"
#include "server/convert/observation_convert.h"
#include "server/convert/session_config_convert.h"
#include "server/metrics/latency_recorder.h"
#include "server/session/event_feed.h"
#include "server/session/redo_log.h"
#include "server/session/session_perception.h"
#include "server/session/step_override.h"
#include "server/store/session_store.h"
#include "server/work/checkpointer.h"
#include "server/work/commit_lead.h"
#include "server/work/perception_workers.h"
#include "server/work/planning_pool.h"
#include "server/work/store_writer.h"

namespace ferret::server {

// What a step needs from the server around it. Borrowed pointers outlive the call.
struct StepContext {
  PlanningPool* pool = nullptr;
  // Where a sensor frame's conversion and perception run; null: on the step's own thread.
  PerceptionWorkers* perception = nullptr;
  LatencyRecorder* metrics = nullptr;  // optional
  // The call's deadline (system clock, as gRPC reports it); planning ends `deadline_margin`
  // seconds before it.
  std::optional<std::chrono::system_clock::time_point> deadline;
  double deadline_margin = 0.05;
  // The client has been gone for the grace (ServerOptions::gone_client_grace_seconds) and no
  // resend waits for the step: a search whose count is not committed yet ends, and its step is
  // not stored (the resend plans it afresh, as it would have run); a committed one runs to its
  // count, which the store already says it ran.
  std::function<bool()> client_gone;
  // Nobody can take the answer: the drain's end cut the call, or another replica holds the
  // session now. The search ends at once.
  std::function<bool()> cut;
  ObservationLimits observation_limits;
  perception::CloudLimits cloud_limits;
  perception::ImageLimits image_limits;
  InputLimits input_limits;  // the budget's
  // Planning seconds a restore may have to re-execute: beyond them a step is committed with
  // its snapshot. 0: every step is.
  double redo_limit_seconds = 2.0;
  // Where a step that is committed with its redo record stores it while its search finishes,
  // `commit_lead_seconds` before the deadline (file comment). Null or 0: after the search.
  StoreWriter* writer = nullptr;
  double commit_lead_seconds = 0.005;
  // When set, the lead follows the store's recent write times instead (commit_lead.h), and
  // each record's time from post to stored is reported to it; commit_lead_seconds still
  // says whether to commit early at all.
  CommitLead* commit_lead = nullptr;
  // Where such a step's complete row is written after the reply (null: `writer`).
  StoreWriter* log_writer = nullptr;
  // Where a sensor step's frame is written while it is perceived and searched (null:
  // `writer`). Apart from `writer`, a redo record does not queue behind other sessions' frames
  // (each compressed and written in 10-40 ms: 8 cloud-frame sessions' records waited up to 80
  // ms); a record waits for its own frame only.
  StoreWriter* frame_writer = nullptr;
};

class ServerSession final : public Checkpointable {
 public:
  // Events a closed session keeps for its watchers (EventFeed keeps kMaxEvents while open):
  // the last one, its close, which ends a watch still reading; a watch that comes later starts
  // from SnapshotEvent. What a closed session keeps stays where it was allocated, among the
  // freed trees of every other session, and keeps their pages resident (few bytes, many
  // pages: a message is many small allocations).
  static constexpr std::size_t kEventsKeptWhenClosed = 1;
  // A new session from its row (config completed and serialized, seed drawn). The row is
  // written to the store. INVALID_ARGUMENT for a config the domain or perception refuses (a
  // target class the semantic model does not have).
  static absl::StatusOr<std::unique_ptr<ServerSession>> Create(StoredSession row,
                                                               SessionStore* store,
                                                               const PerceptionSetup& setup = {});
  // A session read back from the store: its last snapshot and the steps after it, and its
  // last reply. A closed session comes back without its domain (it can be described, not
  // stepped). One that cannot be restored (its config or records refused, re-executing its
  // steps failed or took longer than `restore_limit_seconds` (0: no limit), or
  // kRestoreAttempts restores of it before stopped unfinished: each attempt is counted in the
  // store before it) comes back SESSION_STATE_FAILED, without its domain, with the reason
  // stored; an error only when the store cannot be read or written.
  static constexpr std::uint32_t kRestoreAttempts = 3;
  static absl::StatusOr<std::unique_ptr<ServerSession>> Restore(StoredSession row,
                                                                SessionStore* store,
                                                                const PerceptionSetup& setup = {},
                                                                double restore_limit_seconds = 0.0);
  ~ServerSession() override;  // after the store writes it posted
  ServerSession(const ServerSession&) = delete;
  ServerSession& operator=(const ServerSession&) = delete;

  const std::string& id() const { return id_; }
  const std::string& owner() const { return owner_; }
  const std::string& request_id() const { return request_id_; }
  double created_at() const { return created_at_; }
  // The completed config (parsed again from the row once the session is closed).
  v1::SessionConfig config() const ABSL_LOCKS_EXCLUDED(mu_);

  v1::Session Describe() const ABSL_LOCKS_EXCLUDED(mu_);
  // Describe().state() without copying the rest.
  v1::SessionState state() const ABSL_LOCKS_EXCLUDED(mu_);
  bool closed() const ABSL_LOCKS_EXCLUDED(mu_);
  // When it was closed (Unix seconds), nullopt while it is not.
  std::optional<double> closed_at() const ABSL_LOCKS_EXCLUDED(mu_);
  std::uint64_t next_sequence() const ABSL_LOCKS_EXCLUDED(mu_);

  // One exchange (service.proto, "Idempotency"): the stored reply, marked replayed, for the
  // last completed sequence; ABORTED for any other sequence but the next; FAILED_PRECONDITION
  // when paused, done or closed; otherwise convert, plan on the pool, commit, reply.
  absl::StatusOr<v1::StepReply> Step(std::uint64_t sequence, const v1::Observation& observation,
                                     const v1::PlanningBudget& budget, const StepContext& ctx)
      ABSL_LOCKS_EXCLUDED(step_mu_);

  // The belief after the last step (before the first: the prior), PNG and log-odds on request.
  // `png_scale` pixels per cell side.
  absl::StatusOr<v1::Belief> Belief(bool include_png, bool include_log_odds,
                                    int png_scale = 1) const ABSL_LOCKS_EXCLUDED(mu_);

  absl::StatusOr<v1::Session> Pause() ABSL_LOCKS_EXCLUDED(row_write_mu_, mu_);
  absl::StatusOr<v1::Session> Resume() ABSL_LOCKS_EXCLUDED(row_write_mu_, mu_);
  // Idempotent; drops the domain session and its snapshot, keeps the step log. A step in
  // flight is cancelled and completes (committed with what its search ran) before the close.
  absl::StatusOr<v1::Session> Close() ABSL_LOCKS_EXCLUDED(step_mu_);
  // The next reply carries `action` instead of the planner's (service.proto). INVALID_ARGUMENT
  // for an action the session cannot take now (unknown object id, index out of range);
  // FAILED_PRECONDITION when done or closed. Checked again when applied: an override that has
  // become impossible (its object was removed meanwhile) is dropped and the planner's action
  // returned.
  absl::StatusOr<v1::Session> Override(const v1::Action& action) ABSL_LOCKS_EXCLUDED(step_mu_);

  // Waits up to `timeout` for events numbered above `after` (events count from 1) and appends
  // them to `out` (when not null); returns the number of the last event. Events older than the last
  // 256 are gone: a watcher that falls that far behind skips them.
  std::uint64_t WaitEvents(std::uint64_t after, std::chrono::milliseconds timeout,
                           std::vector<v1::SessionEvent>* out) const;
  // The first event of a watch: the session as it is.
  v1::SessionEvent SnapshotEvent() const ABSL_LOCKS_EXCLUDED(mu_);
  // Signals every WaitEvents (server shutdown); each still returns at an event or its timeout.
  void WakeWatchers() const;

  // Stores the snapshot that steps committed with a redo record deferred: true when stored,
  // false when none was due. With `may_yield` it does nothing (ABORTED) while a step plans or
  // is being committed, gives way to a step, override or close that needs the session
  // meanwhile, and, while the next step is merely queued, waits until the steps to redo hold a
  // quarter of the redo limit's planning time; the next step schedules it again. Without
  // (shutdown), it waits for the session and always stores. Either way it stores only once
  // the session's step rows posted to a StoreWriter are written. The snapshot is written on
  // `writes` when given (Checkpointable), else on this thread.
  absl::StatusOr<bool> Checkpoint(bool may_yield, StoreWriter* writes) override
      ABSL_LOCKS_EXCLUDED(step_mu_, domain_mu_);

 private:
  // `config` and `domain` null: a session that is not stepped (closed or failed).
  ServerSession(StoredSession row, std::shared_ptr<const v1::SessionConfig> config,
                std::unique_ptr<const DomainConfig> domain, SessionStore* store,
                PerceptionSetup setup);

  // A session that could not be restored (Restore): `why` logged and stored in its row.
  static std::unique_ptr<ServerSession> Failed(StoredSession row, SessionStore* store,
                                               const PerceptionSetup& setup,
                                               const std::string& why);

  // --- life cycle (server_session.cc) ---
  v1::Session DescribeLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // config_, or the row's config parsed once the session dropped it.
  v1::SessionConfig ConfigLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // FAILED_PRECONDITION when the session is done, closed or failed.
  absl::Status EndedLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status SetState(v1::SessionState state, v1::SessionOutcome outcome)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(row_write_mu_, mu_);
  void RefreshBeliefLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_)
      ABSL_SHARED_LOCKS_REQUIRED(domain_mu_);
  // Locks domain_mu_, counted in domain_waiters_ while waiting (a checkpoint yields to them).
  void LockDomain() ABSL_EXCLUSIVE_LOCK_FUNCTION(domain_mu_);
  // domain_mu_ for a scope, taken through LockDomain.
  class ABSL_SCOPED_LOCKABLE DomainLock {
   public:
    explicit DomainLock(ServerSession& s) ABSL_EXCLUSIVE_LOCK_FUNCTION(s.domain_mu_) : s_(s) {
      s_.LockDomain();
    }
    ~DomainLock() ABSL_UNLOCK_FUNCTION() { s_.domain_mu_.Unlock(); }
    DomainLock(const DomainLock&) = delete;
    DomainLock& operator=(const DomainLock&) = delete;

   private:
    ServerSession& s_;
  };

  // --- one step (session_step.cc) ---
  // What one Step carries from phase to phase. Its destructor settles what the step leaves
  // uncommitted: perception put back (the session rolled back to the store: rare, a frame
  // perception refuses changes nothing), the domain marked settled, domain_mu_ released.
  struct StepInFlight {
    explicit StepInFlight(ServerSession& s) : session(s) {}
    ~StepInFlight();
    StepInFlight(const StepInFlight&) = delete;
    StepInFlight& operator=(const StepInFlight&) = delete;

    ServerSession& session;
    std::uint64_t sequence = 0;
    const v1::Observation* observation = nullptr;  // the request's, borrowed
    StoredSession row;                             // the session row as the step will store it
    v1::Action pending_override;
    // The object the robot reports it took away since the last step (the last action was its
    // removal and it succeeded), 0 for none: perception retires its track.
    std::uint64_t removed_object = 0;
    bool sensor = false;
    bool holds_domain = false;  // this thread holds domain_mu_ for the step
    absl::StatusOr<planner::object_search::Measurement> measurement =
        absl::InternalError("no observation converted");
    // A sensor step's perception changed the session's pipeline: unless the step is committed
    // (or rolled back already), the session is restored from the store (RollBack).
    bool perception_changed = false;
    bool rolled_back = false;
    // Sensor steps that may be redone, with a writer: the frame's write (PostFrame), which
    // the redo record refers to.
    std::shared_future<absl::Status> frame_write;
    double perception_seconds = 0.0;
    double perception_queue_seconds = 0.0;  // waiting for a perception thread
    StepBudget budget;
    double queue_seconds = 0.0;
    double domain_seconds = 0.0;
    absl::StatusOr<planner::object_search::SessionStep> result =
        absl::InternalError("planning did not run");
    // Whether the step may be re-executed from a redo record (Plan decides; Commit reads it).
    bool may_redo = false;
    std::optional<std::future<absl::Status>> intent;
    std::atomic<bool> intent_posted{false};  // `intent` is set (read by the cancel watcher)
    std::optional<std::uint64_t> intent_simulations;  // the count the posted record holds
    std::optional<absl::Status> intent_stored;
    AppliedAction applied;
    bool committed = false;
  };
  // Phase 1: a replayed reply, ABORTED out of order, FAILED_PRECONDITION when closed, paused
  // or done, INVALID_ARGUMENT for a wrong echoed action id; otherwise nullopt and `step`
  // holds the row and the pending override.
  absl::StatusOr<std::optional<v1::StepReply>> Admit(std::uint64_t sequence,
                                                     const v1::Observation& observation,
                                                     StepInFlight& step)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(step_mu_);
  // Phase 2: the observation converted (and a sensor frame perceived, domain_mu_ taken for
  // it), the budget converted, the deadline checked.
  absl::Status Perceive(const v1::Observation& observation, const v1::PlanningBudget& budget,
                        const StepContext& ctx, StepInFlight& step)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(step_mu_);
  // Whether this session's steps may be committed with a redo record: a redo limit, and one
  // search thread (the search is deterministic only then).
  bool MayRedo(const StepContext& ctx) const;
  // Phase 3: the domain step on a worker of the pool, with the commitment; afterwards the
  // step holds domain_mu_ and, when committed early, knows whether its record was stored.
  absl::Status Plan(const StepContext& ctx, StepInFlight& step)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(step_mu_);
  // Phase 4: the pending override applied to the planned action.
  void ApplyPendingOverride(StepInFlight& step) ABSL_EXCLUSIVE_LOCKS_REQUIRED(step_mu_, domain_mu_);
  // Phase 6: the step's reply becomes the last one; readers and watchers see the new belief.
  void PublishLocked(const v1::StepReply& reply, std::size_t detected,
                     const planner::object_search::SessionStep& result)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) ABSL_SHARED_LOCKS_REQUIRED(domain_mu_);

  // --- the commit protocol (step_commit.cc) ---
  // Phase 5: the step stored (its redo record or snapshot with the session row, or, when its
  // record was stored while it planned, its complete row posted) and published; the reply.
  absl::StatusOr<v1::StepReply> Commit(const StepContext& ctx, StepInFlight& step)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(step_mu_, domain_mu_);
  // The commitment's callback (file comment): decides the simulation count at `point` and
  // posts the redo record with it, or declines (nullopt).
  std::optional<std::uint64_t> CommitIntent(const planner::StopCondition::CommitPoint& point,
                                            double elapsed, const StepContext& ctx,
                                            StepInFlight& step);
  // A step that could not be stored: withdrawn (Withdraw), UNAVAILABLE "nothing changed,
  // resend it".
  absl::Status FailCommit(StepInFlight& step, const absl::Status& why)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(domain_mu_);
  // A step that is not stored: the domain rolled back to the store (unless the session is
  // another replica's now: this copy is dropped), planning over.
  void Withdraw(StepInFlight& step) ABSL_EXCLUSIVE_LOCKS_REQUIRED(domain_mu_);
  // Queues the commitment's write on `writer`: step `sequence` with its redo record only, and
  // the row counting it (row_ follows once stored); its time from post to stored goes to
  // `lead` when given.
  // `redo` makes the record's bytes; it runs on the writer's thread and may read the step in
  // flight (the step waits for the write).
  std::future<absl::Status> PostIntent(std::uint64_t sequence,
                                       std::function<absl::StatusOr<std::string>()> redo,
                                       double queue_seconds, StoreWriter& writer,
                                       LatencyRecorder* metrics, CommitLead* lead);
  // Queues the write of the complete step row (action, reply, timings) and the row as it is
  // by then, after a step stored by PostIntent.
  void PostCompletion(StoredStep step, StoreWriter& writer, LatencyRecorder* metrics);
  // Both: writes `step` with row_ as it is when the write runs (its redo record made by
  // `make_redo` first, when given); `counts_step` first advances that row past the step and
  // makes it row_ once stored. Counted in pending_writes_.
  std::future<absl::Status> PostStepWrite(
      StoredStep step, bool counts_step, StoreWriter& writer, LatencyRecorder* metrics,
      CommitLead* lead = nullptr, std::function<absl::StatusOr<std::string>()> make_redo = {});
  // The redo record of `step` with `simulations` and `override_action`: without the
  // observation when the step's frame was written apart (the frame's write failed: its
  // error), with it packed now otherwise.
  static absl::StatusOr<std::string> RedoBytes(const StepInFlight& step, std::uint64_t simulations,
                                               const v1::Action& override_action);
  // Queues the write of the step's frame (the observation packed, SessionStore::SaveFrame) on
  // `writer`; `observation` is borrowed until the write is done.
  std::shared_future<absl::Status> PostFrame(std::uint64_t sequence,
                                             const v1::Observation& observation,
                                             StoreWriter& writer, LatencyRecorder* metrics);
  void WriteDone() ABSL_LOCKS_EXCLUDED(mu_);

  // --- recovery (session_recovery.cc) ---
  // A step stored with its redo record only (the commitment) whose complete row was never
  // written, as its re-execution rebuilt it.
  struct RebuiltStep {
    StoredStep row;
    v1::StepReply reply;
    bool done = false;
    v1::SessionOutcome outcome = v1::SESSION_OUTCOME_UNSPECIFIED;
  };
  // Loads the last snapshot and re-executes the steps after it (domain_ and perception_);
  // `incomplete` (optional) gets the re-executed steps whose complete row is missing.
  // `limit_seconds` > 0: DEADLINE_EXCEEDED when re-executing takes longer (checked between
  // steps).
  absl::Status LoadFromStore(std::vector<RebuiltStep>* incomplete = nullptr,
                             double limit_seconds = 0.0) ABSL_EXCLUSIVE_LOCKS_REQUIRED(domain_mu_);
  absl::Status RollBack() ABSL_EXCLUSIVE_LOCKS_REQUIRED(domain_mu_);
  // Their rows written, and the last one's reply made the last reply (Restore).
  void CompleteRebuiltSteps(const std::vector<RebuiltStep>& rebuilt)
      ABSL_LOCKS_EXCLUDED(row_write_mu_, mu_);
  // The stored form of the perception state and the domain session. With `yield`, stops early
  // (returns nullopt) as soon as yield() is true.
  std::optional<world::PageString> SnapshotBytes(const std::function<bool()>& yield) const
      ABSL_SHARED_LOCKS_REQUIRED(domain_mu_);
  // Checkpoint's part under domain_mu_: the snapshot's bytes and the step they follow
  // (`sequence`), nullopt when none is due, ABORTED while a step is being committed or arrives.
  absl::StatusOr<std::optional<world::PageString>> CheckpointBytesLocked(bool may_yield,
                                                                         std::uint64_t* sequence)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(domain_mu_);

  const std::string id_;
  const std::string owner_;
  const std::string request_id_;
  const double created_at_;
  // The config as a message and converted, for steps, restores and the belief picture. A
  // closed session drops both (Close: it keeps only what describes it, and row_.config holds
  // the config's bytes); a failed or restored closed session never has domain_config_. Reset
  // holding step_mu_, domain_mu_ and mu_; read holding one of them (steps, which only reach
  // them after EndedLocked, hold step_mu_).
  std::shared_ptr<const v1::SessionConfig> config_;
  std::unique_ptr<const DomainConfig> domain_config_;
  SessionStore* const store_;
  const PerceptionSetup perception_setup_;

  // Serialises Step, Override and Close (held while a step is queued).
  absl::Mutex step_mu_ ABSL_ACQUIRED_BEFORE(domain_mu_);
  // Guards the domain session and perception: held while they change and while a checkpoint
  // reads them, not while a measurement step waits for a worker.
  mutable absl::Mutex domain_mu_ ABSL_ACQUIRED_BEFORE(row_write_mu_);
  std::atomic<int> domain_waiters_{0};  // waiting for domain_mu_ (a checkpoint yields to them)
  bool uncommitted_ ABSL_GUARDED_BY(domain_mu_) = false;  // changed by a step not committed yet
  std::unique_ptr<planner::object_search::SearchSession> domain_ ABSL_GUARDED_BY(domain_mu_);
  // Sensor frames: the session's perception (fused map, tracks), persisted with the snapshot.
  std::unique_ptr<perception::Pipeline> perception_ ABSL_GUARDED_BY(domain_mu_);
  // A sensor frame was processed: its state is snapshotted.
  bool perception_used_ ABSL_GUARDED_BY(domain_mu_) = false;
  // Steps committed with a redo record after the stored snapshot (a checkpoint reads it
  // without step_mu_).
  RedoLog redo_log_;
  // Simulations per second of the last step's search (0 before one): what a commitment to a
  // count without a deadline expects a restore to re-execute (CommitIntent).
  std::atomic<double> last_plan_rate_{0.0};
  // Close is waiting for the step in flight: its search is cancelled (Plan).
  std::atomic<bool> closing_{false};
  // A resend of the step in flight with another budget came (its robot gave up on that
  // search and wants an answer now): its search is cancelled (Plan), grace or not.
  std::atomic<bool> superseded_{false};
  // A resend of the step in flight with the same budget waits for it: its client's going away
  // no longer ends the search (Plan), however long the grace (a replica resumed from a pause
  // may need longer than that to finish it).
  std::atomic<bool> awaited_{false};

  // Serialises the writes of the session row, so that each writes row_ as it is then: taken
  // before mu_, held while the store writes (mu_ is not: readers and steps go on).
  absl::Mutex row_write_mu_ ABSL_ACQUIRED_BEFORE(mu_);

  mutable absl::Mutex mu_;
  int pending_writes_ ABSL_GUARDED_BY(mu_) = 0;  // posted to a StoreWriter, not yet run
  StoredSession row_ ABSL_GUARDED_BY(mu_);
  bool planning_ ABSL_GUARDED_BY(mu_) = false;
  // The step admitted and not yet ended: its sequence and budget (a resend compares them).
  struct InFlight {
    std::uint64_t sequence = 0;
    double seconds = 0.0;
    std::uint64_t simulations = 0;
  };
  std::optional<InFlight> in_flight_ ABSL_GUARDED_BY(mu_);
  std::optional<v1::StepReply> last_reply_ ABSL_GUARDED_BY(mu_);
  // A closed session's last reply, serialized at the close (one allocation, not a message's
  // many); last_reply_ is then empty.
  std::string closed_reply_ ABSL_GUARDED_BY(mu_);
  // A closed session's belief in brief (its objects, the best P(target)), kept for Describe
  // and the watch's snapshot when the belief is gone.
  v1::BeliefSummary closed_belief_ ABSL_GUARDED_BY(mu_);
  // A closed session's last action, serialized (last_action_ is then empty).
  std::string closed_action_ ABSL_GUARDED_BY(mu_);
  v1::Action last_action_ ABSL_GUARDED_BY(mu_);
  v1::Belief belief_ ABSL_GUARDED_BY(mu_);
  EventFeed events_;
};

}  // namespace ferret::server

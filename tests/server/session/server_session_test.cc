// Deferred snapshots: steps committed with a redo record only, a restore that re-executes
// them, and the background checkpoint, on a real SQLite store with measurement observations of
// a suite scene.
#include "server/session/server_session.h"

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/convert/scene_convert.h"
#include "server/session/redo_record.h"
#include "server/session/session_registry.h"
#include "server/store/sqlite_session_store.h"
#include "server/work/planning_pool.h"
#include "sim/measurement_world.h"
#include "sim/scene_yaml.h"
#include "tests/server/store/temp_store.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;

using testing::TempStore;

void ExpectSameStep(const v1::StepReply& a, const v1::StepReply& b) {
  EXPECT_EQ(a.action().SerializeAsString(), b.action().SerializeAsString());
  EXPECT_EQ(a.stats().simulations_fresh(), b.stats().simulations_fresh());
  EXPECT_EQ(a.stats().simulations_inherited(), b.stats().simulations_inherited());
  EXPECT_EQ(a.stats().tree_nodes(), b.stats().tree_nodes());
  EXPECT_EQ(a.stats().particles(), b.stats().particles());
  EXPECT_DOUBLE_EQ(a.belief().best_target_probability(), b.belief().best_target_probability());
}

// One session of hidden_1 stepping against a measurement world, budgets in simulations so that
// runs are reproducible.
class DeferredSnapshotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/hidden_1.yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = *std::move(scene);
    auto world = sim::MeasurementWorld::Create(scene_, {}, 5);
    ASSERT_TRUE(world.ok());
    world_ = *std::move(world);
    budget_.set_simulations(400);
  }

  // A store in a fresh file `name`, a registry on it, and one session in it.
  void OpenSession(const char* name) {
    auto store = SqliteSessionStore::Open(TempStore(name));
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    registry_ = std::make_unique<SessionRegistry>(store_.get(), RegistryLimits{});
    session_ = NewSession(*registry_);
    ASSERT_TRUE(session_);
  }

  std::shared_ptr<ServerSession> NewSession(SessionRegistry& registry) {
    v1::CreateSessionRequest request;
    *request.mutable_config() = client::SessionConfigFor(scene_);
    request.mutable_config()->set_planner(v1::PLANNER_KIND_GPOMCP);
    request.mutable_config()->set_seed(11);
    auto session = registry.Create(Principal{}, request);
    EXPECT_TRUE(session.ok()) << session.status();
    return session.ok() ? *session : nullptr;
  }

  v1::Observation NextObservation() {
    return client::ToObservation(world_->Observe(), scene_.workspace, last_action_id_);
  }

  // Steps `session` with `observation` and executes the action in the world.
  v1::StepReply StepAndExecute(ServerSession& session, const v1::Observation& observation) {
    auto reply = session.Step(sequence_, observation, budget_, Context());
    EXPECT_TRUE(reply.ok()) << reply.status();
    if (!reply.ok()) return {};
    ++sequence_;
    last_action_id_ = reply->action().action_id();
    std::uint64_t track = 0;
    const os::ActionChoice choice = client::FromProto(reply->action(), *world_, &track);
    world_->Execute(choice, track);
    return *reply;
  }

  // A second server on `store` restores `session`, and the restored copy answers the next
  // observation as `session` does (which then executes it).
  void ExpectRestoreContinuesLikeTheOriginal(SqliteSessionStore* store, ServerSession& session) {
    SessionRegistry restarted(store, {});
    ASSERT_EQ(*restarted.RestoreAll(), 1);
    auto restored = restarted.Find(Principal{}, session.id());
    ASSERT_TRUE(restored.ok());
    EXPECT_EQ((*restored)->next_sequence(), session.next_sequence());
    const v1::Observation next = NextObservation();
    auto from_restored = (*restored)->Step(sequence_, next, budget_, Context());
    ASSERT_TRUE(from_restored.ok()) << from_restored.status();
    ExpectSameStep(StepAndExecute(session, next), *from_restored);
  }

  StepContext Context() {
    StepContext ctx;
    ctx.pool = &pool_;
    ctx.metrics = &metrics_;
    ctx.redo_limit_seconds = redo_limit_seconds_;
    ctx.writer = writer_.get();
    ctx.log_writer = log_writer_.get();
    ctx.commit_lead = commit_lead_;
    return ctx;
  }

  void TearDown() override {
    if (writer_) writer_->Flush();
    if (log_writer_) log_writer_->Flush();
  }

  sim::Scene scene_;
  std::unique_ptr<sim::MeasurementWorld> world_;
  std::unique_ptr<SqliteSessionStore> store_;
  std::unique_ptr<SessionRegistry> registry_;
  std::shared_ptr<ServerSession> session_;
  v1::PlanningBudget budget_;
  PlanningPool pool_{1, 4};
  LatencyRecorder metrics_;
  CommitLead* commit_lead_ = nullptr;        // Context()'s, when set
  std::unique_ptr<StoreWriter> writer_;      // null: the redo record is stored after the search
  std::unique_ptr<StoreWriter> log_writer_;  // null: writer_ writes the complete rows too
  double redo_limit_seconds_ = 60.0;
  std::uint64_t sequence_ = 1;
  std::uint64_t last_action_id_ = 0;
};

TEST_F(DeferredSnapshotTest, ARestoreReExecutesTheStepsAfterTheLastSnapshotExactly) {
  ASSERT_NO_FATAL_FAILURE(OpenSession("deferred.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* session = session_.get();

  StepAndExecute(*session, NextObservation());
  StepAndExecute(*session, NextObservation());
  // An operator's override is part of what a redo must reproduce.
  v1::Action move;
  move.mutable_move_head()->set_index(1);
  ASSERT_TRUE(session->Override(move).ok());
  const v1::StepReply overridden = StepAndExecute(*session, NextObservation());
  EXPECT_TRUE(overridden.action().overridden());

  // Nothing has been snapshotted: the store holds three redo records.
  auto snapshot = store->LoadSnapshot(session->id());
  ASSERT_TRUE(snapshot.ok());
  EXPECT_FALSE(snapshot->has_value());
  auto steps = store->LoadStepsAfter(session->id(), 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 3u);
  for (const StoredStep& s : *steps) EXPECT_FALSE(s.redo.empty());

  // A second server on the same store: the restored session continues like the original.
  ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal(store, *session));

  // The checkpoint stores the snapshot after step 4; nothing is left to redo.
  auto stored = session->Checkpoint(false, nullptr);
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_TRUE(*stored);
  EXPECT_FALSE(*session->Checkpoint(false, nullptr));  // nothing is due any more
  snapshot = store->LoadSnapshot(session->id());
  ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
  EXPECT_EQ((*snapshot)->sequence, 4u);
  EXPECT_TRUE(store->LoadStepsAfter(session->id(), 4)->empty());

  // Snapshot after step 4 plus the redo of step 5 restores exactly too.
  StepAndExecute(*session, NextObservation());
  ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal(store, *session));
}

// A restart restores its sessions side by side (RegistryLimits::restore_threads) and registers
// them in the order they were created, each where it stood.
// A closed session keeps only what describes it (its definition dropped, the config read back
// from its row): it still describes itself with its config, before and after a restart, and
// refuses steps.
TEST_F(DeferredSnapshotTest, AClosedSessionStillDescribesItselfAndRefusesSteps) {
  OpenSession("closed_describes.db");
  StepAndExecute(*session_, NextObservation());
  const v1::Session open = session_->Describe();
  const std::string config = open.config().SerializeAsString();
  ASSERT_GT(open.objects(), 0u);
  ASSERT_TRUE(session_->Close().ok());
  const v1::Session closed = session_->Describe();
  EXPECT_EQ(closed.state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(closed.steps(), 1u);
  EXPECT_EQ(closed.objects(), open.objects());
  ASSERT_TRUE(open.has_last_action());
  EXPECT_EQ(closed.last_action().SerializeAsString(), open.last_action().SerializeAsString());
  EXPECT_EQ(closed.config().SerializeAsString(), config);
  EXPECT_EQ(session_->config().SerializeAsString(), config);
  EXPECT_EQ(session_->Step(sequence_, NextObservation(), budget_, Context()).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(session_->Belief(true, false, 1).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(session_->SnapshotEvent().step().action().SerializeAsString(),
            closed.last_action().SerializeAsString());
  std::vector<v1::SessionEvent> events;  // the close event, kept for a watch still reading
  session_->WaitEvents(0, std::chrono::milliseconds(0), &events);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].session().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ(events[0].session().objects(), open.objects());

  SessionRegistry restarted(store_.get(), {});
  ASSERT_EQ(*restarted.RestoreAll(), 1);
  auto restored = restarted.Find(Principal{}, session_->id());
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ((*restored)->Describe().config().SerializeAsString(), config);
  EXPECT_EQ((*restored)->Describe().state(), v1::SESSION_STATE_CLOSED);
  EXPECT_EQ((*restored)->Describe().objects(), open.objects());
  EXPECT_EQ((*restored)->Describe().last_action().SerializeAsString(),
            open.last_action().SerializeAsString());
  EXPECT_EQ((*restored)->Step(sequence_, NextObservation(), budget_, Context()).status().code(),
            absl::StatusCode::kFailedPrecondition);
}

// Once closed, a session is listed from what the registry kept at its close and read back
// from the store for any call that needs it: the same answers as the session itself gave.
TEST_F(DeferredSnapshotTest, AClosedSessionIsListedAndFoundAgainFromTheStore) {
  OpenSession("closed_listed.db");
  StepAndExecute(*session_, NextObservation());
  const v1::Observation last = NextObservation();
  const v1::StepReply answered = StepAndExecute(*session_, last);
  ASSERT_TRUE(session_->Close().ok());
  const v1::Session closed = session_->Describe();
  registry_->Closed(session_->id());

  EXPECT_TRUE(registry_->All().empty());  // nothing to checkpoint or wake
  EXPECT_EQ(registry_->open_sessions(), 0);
  const auto census = registry_->Census();
  ASSERT_EQ(census.size(), 1u);
  EXPECT_EQ(census.begin()->first,
            std::make_pair(v1::PLANNER_KIND_GPOMCP, v1::SESSION_STATE_CLOSED));
  v1::ListSessionsRequest list;
  auto listed = registry_->List(Principal{}, list);
  ASSERT_TRUE(listed.ok());
  EXPECT_EQ(listed->sessions_size(), 0);
  list.set_include_closed(true);
  listed = registry_->List(Principal{}, list);
  ASSERT_TRUE(listed.ok());
  ASSERT_EQ(listed->sessions_size(), 1);
  EXPECT_EQ(listed->sessions(0).SerializeAsString(), closed.SerializeAsString());

  auto found = registry_->Find(Principal{}, session_->id());
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_NE(found->get(), session_.get());
  EXPECT_EQ((*found)->Describe().SerializeAsString(), closed.SerializeAsString());
  EXPECT_EQ((*found)->SnapshotEvent().step().SerializeAsString(),
            session_->SnapshotEvent().step().SerializeAsString());
  EXPECT_EQ((*found)->SnapshotEvent().step().action().SerializeAsString(),
            answered.action().SerializeAsString());
  // Steps, resent or new, are refused as the session itself refuses them.
  for (std::uint64_t sequence : {sequence_ - 1, sequence_}) {
    const absl::Status refused = (*found)->Step(sequence, last, budget_, Context()).status();
    EXPECT_EQ(refused, session_->Step(sequence, last, budget_, Context()).status());
    EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition);
  }
  EXPECT_TRUE((*found)->Close().ok());  // closing again changes nothing
  EXPECT_EQ((*found)->Describe().SerializeAsString(), closed.SerializeAsString());
  EXPECT_EQ(
      registry_->Find(Principal{"someone else", Role::kRobot}, session_->id()).status().code(),
      absl::StatusCode::kPermissionDenied);
}

TEST_F(DeferredSnapshotTest, SessionsRestoredSideBySideComeBackInTheirOrder) {
  ASSERT_NO_FATAL_FAILURE(OpenSession("side-by-side.db"));
  std::vector<std::string> ids = {session_->id()};
  for (int i = 0; i < 4; ++i) ids.push_back(NewSession(*registry_)->id());
  StepAndExecute(*session_, NextObservation());
  StepAndExecute(*session_, NextObservation());
  RegistryLimits limits;
  limits.restore_threads = 3;
  SessionRegistry restarted(store_.get(), limits);
  ASSERT_EQ(*restarted.RestoreAll(), 5);
  std::vector<std::string> order;
  for (const auto& s : restarted.All()) order.push_back(s->id());
  EXPECT_EQ(order, ids);
  EXPECT_EQ((*restarted.Find(Principal{}, ids[0]))->next_sequence(), 3u);
  EXPECT_EQ((*restarted.Find(Principal{}, ids[4]))->next_sequence(), 1u);
  const v1::Observation next = NextObservation();
  auto from_restored =
      (*restarted.Find(Principal{}, ids[0]))->Step(sequence_, next, budget_, Context());
  ASSERT_TRUE(from_restored.ok()) << from_restored.status();
  ExpectSameStep(StepAndExecute(*session_, next), *from_restored);
}

TEST_F(DeferredSnapshotTest, WithoutARedoLimitEveryStepIsSnapshottedBeforeItsReply) {
  redo_limit_seconds_ = 0.0;
  ASSERT_NO_FATAL_FAILURE(OpenSession("every-step.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* session = session_.get();
  for (std::uint64_t n = 1; n <= 2; ++n) {
    StepAndExecute(*session, NextObservation());
    auto snapshot = store->LoadSnapshot(session->id());
    ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
    EXPECT_EQ((*snapshot)->sequence, n);
    EXPECT_TRUE((*store->LoadLastStep(session->id()))->redo.empty());
  }
}

TEST_F(DeferredSnapshotTest, PlanningBeyondTheRedoLimitIsSnapshottedWithTheStep) {
  // A limit below one step's planning: each step carries its snapshot.
  redo_limit_seconds_ = 1e-9;
  ASSERT_NO_FATAL_FAILURE(OpenSession("over-limit.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* session = session_.get();
  StepAndExecute(*session, NextObservation());
  StepAndExecute(*session, NextObservation());
  auto snapshot = store->LoadSnapshot(session->id());
  ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
  EXPECT_EQ((*snapshot)->sequence, 2u);
}

TEST_F(DeferredSnapshotTest, ADamagedRedoRecordFailsItsSessionAndTheOthersStillRestore) {
  ASSERT_NO_FATAL_FAILURE(OpenSession("damaged.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* damaged = session_.get();
  StepAndExecute(*damaged, NextObservation());
  // Overwrite the step's redo record with bytes that are not one.
  auto last = store->LoadLastStep(damaged->id());
  ASSERT_TRUE(last.ok() && last->has_value());
  StoredStep broken = **last;
  broken.redo = "not a redo record";
  auto rows = store->LoadSessions();
  ASSERT_TRUE(rows.ok() && rows->size() == 1);
  ASSERT_TRUE(store->CommitStep(rows->front(), broken, std::nullopt).ok());
  std::shared_ptr<ServerSession> healthy = NewSession(*registry_);
  ASSERT_TRUE(healthy);

  // Back as a failed session, with the reason, refusing steps; the store says so too.
  auto restored = ServerSession::Restore(rows->front(), store);
  ASSERT_TRUE(restored.ok()) << restored.status();
  const v1::Session described = (*restored)->Describe();
  EXPECT_EQ(described.state(), v1::SESSION_STATE_FAILED);
  EXPECT_NE(described.failure().find("not a redo record"), std::string::npos)
      << described.failure();
  StepContext ctx = Context();
  EXPECT_EQ((*restored)->Step(2, NextObservation(), budget_, ctx).status().code(),
            absl::StatusCode::kFailedPrecondition);
  SessionRegistry restarted(store, {});
  EXPECT_EQ(*restarted.RestoreAll(), 2);
  EXPECT_TRUE(restarted.Find(Principal{}, healthy->id()).ok());
  auto again = restarted.Find(Principal{}, damaged->id());
  ASSERT_TRUE(again.ok());
  EXPECT_EQ((*again)->Describe().state(), v1::SESSION_STATE_FAILED);
}

// A record that decodes but holds an observation the session cannot take (here a sensor frame
// with an empty cloud) fails its session with the reason, as a damaged one does, and never
// brings the restore down.
TEST_F(DeferredSnapshotTest, ARedoRecordWithAnObservationTheSessionRefusesFailsItsSession) {
  ASSERT_NO_FATAL_FAILURE(OpenSession("refused-record.db"));
  SqliteSessionStore* store = store_.get();
  StepAndExecute(*session_, NextObservation());
  auto last = store->LoadLastStep(session_->id());
  ASSERT_TRUE(last.ok() && last->has_value());
  StoredStep refused = **last;
  RedoRecord record;
  record.simulations = 10;
  record.observation.mutable_sensor_frame()->mutable_cloud();
  refused.redo = EncodeRedo(record);
  auto rows = store->LoadSessions();
  ASSERT_TRUE(rows.ok() && rows->size() == 1);
  ASSERT_TRUE(store->CommitStep(rows->front(), refused, std::nullopt).ok());
  auto restored = ServerSession::Restore(rows->front(), store);
  ASSERT_TRUE(restored.ok()) << restored.status();
  const v1::Session described = (*restored)->Describe();
  EXPECT_EQ(described.state(), v1::SESSION_STATE_FAILED);
  EXPECT_NE(described.failure().find("step 1"), std::string::npos) << described.failure();
}

// Forwards to a store, but loses the complete row of steps stored with their redo record
// first while `lose_completions` is set, as a server stopped right after the reply would, and
// takes `intent_delay` longer to store a redo record, as a slow disk would.
class FaultyStore final : public SessionStore {
 public:
  explicit FaultyStore(SessionStore* inner) : inner_(inner) {}
  std::atomic<bool> lose_completions{false};
  std::chrono::milliseconds intent_delay{0};

  absl::Status CreateSession(const StoredSession& s) override { return inner_->CreateSession(s); }
  absl::Status CommitStep(const StoredSession& s, const StoredStep& step,
                          std::optional<std::string_view> snapshot) override {
    const bool redo_only = !snapshot && step.action.empty();
    if (lose_completions && !step.action.empty() && !snapshot) {
      return absl::UnavailableError("the server stopped");
    }
    if (redo_only) std::this_thread::sleep_for(intent_delay);
    return inner_->CommitStep(s, step, snapshot);
  }
  absl::Status SaveFrame(const std::string& id, std::uint64_t sequence,
                         std::string_view frame) override {
    return inner_->SaveFrame(id, sequence, frame);
  }
  absl::Status SaveSnapshot(const std::string& id, std::uint64_t sequence,
                            std::string_view snapshot) override {
    return inner_->SaveSnapshot(id, sequence, snapshot);
  }
  absl::Status UpdateSession(const StoredSession& s) override { return inner_->UpdateSession(s); }
  absl::StatusOr<std::vector<StoredSession>> LoadSessions() override {
    return inner_->LoadSessions();
  }
  absl::StatusOr<std::optional<StoredSnapshot>> LoadSnapshot(const std::string& id) override {
    return inner_->LoadSnapshot(id);
  }
  absl::StatusOr<std::vector<StoredStep>> LoadStepsAfter(const std::string& id,
                                                         std::uint64_t sequence) override {
    return inner_->LoadStepsAfter(id, sequence);
  }
  absl::StatusOr<std::optional<StoredStep>> LoadLastStep(const std::string& id) override {
    return inner_->LoadLastStep(id);
  }
  absl::Status DropSnapshot(const std::string& id) override { return inner_->DropSnapshot(id); }

 private:
  SessionStore* inner_;
};

TEST_F(DeferredSnapshotTest, AStepStoresItsRedoRecordWhileItsSearchFinishes) {
  writer_ = std::make_unique<StoreWriter>();
  budget_.set_simulations(0);
  budget_.set_seconds(0.1);
  ASSERT_NO_FATAL_FAILURE(OpenSession("commitment.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* session = session_.get();
  const v1::StepReply first = StepAndExecute(*session, NextObservation());
  const v1::StepReply second = StepAndExecute(*session, NextObservation());
  EXPECT_EQ(metrics_.Summary("redo_intent").count, 2u);
  // The count fixed 5 ms before the deadline is the count the search ran, and the search
  // still used its budget.
  writer_->Flush();
  auto steps = store->LoadStepsAfter(session->id(), 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const v1::StepReply& reply = i == 0 ? first : second;
    auto redo = DecodeRedo((*steps)[i].redo);
    ASSERT_TRUE(redo.ok()) << redo.status();
    EXPECT_EQ(redo->simulations, reply.stats().simulations_fresh());
    EXPECT_GT(reply.stats().planning_seconds(), 0.05);
    // And the complete row followed the reply.
    v1::StepReply logged;
    ASSERT_TRUE(logged.ParseFromString((*steps)[i].reply));
    EXPECT_EQ(logged.action().SerializeAsString(), reply.action().SerializeAsString());
    EXPECT_FALSE((*steps)[i].action.empty());
  }

  // Re-executed from those counts, the steps give the same session.
  budget_.set_seconds(0.0);
  budget_.set_simulations(400);
  ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal(store, *session));
}

TEST_F(DeferredSnapshotTest, ASlowStoreMovesTheCommitmentEarlier) {
  writer_ = std::make_unique<StoreWriter>();
  budget_.set_simulations(0);
  budget_.set_seconds(0.2);
  auto opened = SqliteSessionStore::Open(TempStore("slow-intent.db"));
  ASSERT_TRUE(opened.ok()) << opened.status();
  store_ = *std::move(opened);
  FaultyStore slow(store_.get());
  slow.intent_delay = std::chrono::milliseconds(30);
  SessionRegistry registry(&slow, {});
  std::shared_ptr<ServerSession> session = NewSession(registry);
  ASSERT_TRUE(session);
  CommitLeadOptions options;
  options.window = 2;
  CommitLead lead(options);
  commit_lead_ = &lead;
  EXPECT_DOUBLE_EQ(lead.Seconds(0.2), 0.005);
  for (int i = 0; i < 3; ++i) StepAndExecute(*session, NextObservation());
  // Each record took 30 ms or more to store: the steps after the first posted theirs that much
  // earlier (up to a quarter of the 0.2 s budget).
  EXPECT_GE(lead.Seconds(0.2), 0.031);
  EXPECT_LE(lead.Seconds(0.2), 0.05);
  const LatencySummary used = metrics_.Summary("commit_lead");
  EXPECT_EQ(used.count, 3u);
  EXPECT_GE(used.max, 0.031);
}

TEST_F(DeferredSnapshotTest, ACheckpointWaitsForTheStepRowsBeingWritten) {
  // A snapshot covering a step whose complete row is not written yet would leave a restore
  // with neither the step to re-execute nor its reply.
  writer_ = std::make_unique<StoreWriter>();
  log_writer_ = std::make_unique<StoreWriter>(std::chrono::milliseconds(1500));
  ASSERT_NO_FATAL_FAILURE(OpenSession("row-before-snapshot.db"));
  SqliteSessionStore* store = store_.get();
  ServerSession* session = session_.get();
  // The first step teaches the session its rate; a count without a deadline is committed
  // while the search runs from the second on.
  StepAndExecute(*session, NextObservation());
  ASSERT_TRUE(session->Checkpoint(false, nullptr).ok());
  StepAndExecute(*session, NextObservation());
  EXPECT_TRUE((*store->LoadLastStep(session->id()))->action.empty());
  const absl::StatusOr<bool> yielded = session->Checkpoint(true, nullptr);
  EXPECT_EQ(yielded.status().code(), absl::StatusCode::kAborted) << yielded.status();
  EXPECT_EQ((*store->LoadSnapshot(session->id()))->sequence, 1u);           // the first step's only
  const absl::StatusOr<bool> stored = session->Checkpoint(false, nullptr);  // waits for the row
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_TRUE(*stored);
  EXPECT_FALSE((*store->LoadLastStep(session->id()))->action.empty());
  EXPECT_EQ((*store->LoadSnapshot(session->id()))->sequence, 2u);
}

TEST_F(DeferredSnapshotTest, StepsWhoseCompleteRowsWereLostAreCompletedByTheRestore) {
  writer_ = std::make_unique<StoreWriter>();
  auto opened = SqliteSessionStore::Open(TempStore("lost-completion.db"));
  ASSERT_TRUE(opened.ok()) << opened.status();
  store_ = *std::move(opened);
  FaultyStore losing(store_.get());
  SessionRegistry registry(&losing, {});
  std::shared_ptr<ServerSession> session = NewSession(registry);
  ASSERT_TRUE(session);
  StepAndExecute(*session, NextObservation());
  while (writer_->pending() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  losing.lose_completions = true;
  StepAndExecute(*session, NextObservation());
  const v1::Observation observation = NextObservation();
  const v1::StepReply answered = StepAndExecute(*session, observation);
  while (writer_->pending() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  auto steps = store_->LoadStepsAfter(session->id(), 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 3u);
  EXPECT_FALSE((*steps)[0].action.empty());
  EXPECT_TRUE((*steps)[1].action.empty());  // their redo records only
  EXPECT_TRUE((*steps)[2].action.empty());

  // After a restart the robot, which got the answer or not, resends step 3: it gets the same
  // action, and the store holds every step's complete row again.
  SessionRegistry restarted(store_.get(), {});
  ASSERT_EQ(*restarted.RestoreAll(), 1);
  auto restored = restarted.Find(Principal{}, session->id());
  ASSERT_TRUE(restored.ok());
  EXPECT_EQ((*restored)->next_sequence(), 4u);
  auto replayed = (*restored)->Step(3, observation, budget_, Context());
  ASSERT_TRUE(replayed.ok()) << replayed.status();
  EXPECT_TRUE(replayed->replayed());
  EXPECT_EQ(replayed->action().SerializeAsString(), answered.action().SerializeAsString());
  EXPECT_EQ(replayed->stats().simulations_fresh(), answered.stats().simulations_fresh());
  steps = store_->LoadStepsAfter(session->id(), 0);
  ASSERT_TRUE(steps.ok());
  for (const StoredStep& step : *steps) {
    EXPECT_FALSE(step.action.empty()) << "step " << step.sequence;
    v1::StepReply logged;
    EXPECT_TRUE(logged.ParseFromString(step.reply));
    EXPECT_EQ(logged.sequence(), step.sequence);
  }
  v1::StepReply third;
  ASSERT_TRUE(third.ParseFromString((*steps)[2].reply));
  EXPECT_EQ(third.action().SerializeAsString(), answered.action().SerializeAsString());
  // And both go on alike.
  losing.lose_completions = false;
  const v1::Observation next = NextObservation();
  auto from_restored = (*restored)->Step(sequence_, next, budget_, Context());
  ASSERT_TRUE(from_restored.ok()) << from_restored.status();
  ExpectSameStep(StepAndExecute(*session, next), *from_restored);
  writer_->Flush();
}

}  // namespace
}  // namespace ferret::server

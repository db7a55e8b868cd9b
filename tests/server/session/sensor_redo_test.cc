// Sensor steps committed with redo records: the frame the robot sent is the record, a restore
// runs it through perception again, and a snapshot drops the frames it covers. A real SQLite
// store, frames rendered from a suite scene.
#include <chrono>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "client/sim/simulated_robot.h"
#include "server/session/redo_record.h"
#include "server/session/server_session.h"
#include "server/session/session_registry.h"
#include "server/store/sqlite_session_store.h"
#include "server/work/planning_pool.h"
#include "server/work/store_writer.h"
#include "sim/scene_yaml.h"
#include "tests/server/store/temp_store.h"

namespace ferret::server {
namespace {

using testing::TempStore;

// The belief as two copies of one session must report it (the session's id and the tree's
// allocated bytes aside).
std::string Comparable(const absl::StatusOr<v1::Belief>& belief) {
  EXPECT_TRUE(belief.ok()) << belief.status();
  if (!belief.ok()) return {};
  v1::Belief b = *belief;
  b.clear_session_id();
  b.mutable_stats()->clear_tree_bytes();
  return b.SerializeAsString();
}

class SensorRedoTest : public ::testing::Test {
 protected:
  void SetUp() override { Start("hidden_1", v1::PLANNER_KIND_GPOMCP); }

  // A robot in the suite's scene `scene_name` and a session of `planner` on it.
  void Start(const std::string& scene_name, v1::PlannerKind planner) {
    auto scene =
        sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/" + scene_name + ".yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    client::SimulatedRobotOptions options;
    options.world_seed = 3;
    options.sensor_frames = true;
    auto robot = client::SimulatedRobot::Create(*scene, options);
    ASSERT_TRUE(robot.ok()) << robot.status();
    robot_ = *std::move(robot);
    auto store = SqliteSessionStore::Open(TempStore("sensor-redo.db"));
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = *std::move(store);
    registry_ = std::make_unique<SessionRegistry>(store_.get(), RegistryLimits{});
    v1::CreateSessionRequest request;
    *request.mutable_config() = robot_->config();
    request.mutable_config()->set_planner(planner);
    request.mutable_config()->set_seed(7);
    auto session = registry_->Create(Principal{}, request);
    ASSERT_TRUE(session.ok()) << session.status();
    session_ = *session;
    budget_.set_simulations(300);
  }

  void TearDown() override { writer_.Flush(); }

  StepContext Context() {
    StepContext ctx;
    ctx.pool = &pool_;
    ctx.metrics = &metrics_;
    ctx.redo_limit_seconds = 60.0;
    ctx.writer = &writer_;
    return ctx;
  }

  // Steps the original session with the robot's frame and executes the answer.
  v1::StepReply StepAndExecute() {
    auto reply = session_->Step(sequence_, robot_->Observe(), budget_, Context());
    EXPECT_TRUE(reply.ok()) << reply.status();
    if (!reply.ok()) return {};
    ++sequence_;
    robot_->Execute(reply->action(), session_->config().planner_options());
    return *reply;
  }

  // A second server on the store restores the session, and it answers the next frame with
  // the same perception (objects, boxes, scores) and the same search as the original.
  void ExpectRestoreContinuesLikeTheOriginal() {
    SessionRegistry restarted(store_.get(), {});
    ASSERT_EQ(*restarted.RestoreAll(), 1);
    auto restored = restarted.Find(Principal{}, session_->id());
    ASSERT_TRUE(restored.ok());
    EXPECT_EQ(Comparable((*restored)->Belief(false, false)),
              Comparable(session_->Belief(false, false)));
    auto from_restored = (*restored)->Step(sequence_, robot_->Observe(), budget_, Context());
    ASSERT_TRUE(from_restored.ok()) << from_restored.status();
    const v1::StepReply original = StepAndExecute();
    EXPECT_EQ(from_restored->action().SerializeAsString(), original.action().SerializeAsString());
    EXPECT_EQ(from_restored->stats().tree_nodes(), original.stats().tree_nodes());
    EXPECT_EQ(from_restored->stats().particles(), original.stats().particles());
    EXPECT_EQ(from_restored->belief().SerializeAsString(), original.belief().SerializeAsString());
    EXPECT_EQ(Comparable((*restored)->Belief(false, false)),
              Comparable(session_->Belief(false, false)));
  }

  std::unique_ptr<client::SimulatedRobot> robot_;
  std::unique_ptr<SqliteSessionStore> store_;
  std::unique_ptr<SessionRegistry> registry_;
  std::shared_ptr<ServerSession> session_;
  v1::PlanningBudget budget_;
  PlanningPool pool_{1, 4};
  LatencyRecorder metrics_;
  StoreWriter writer_;
  std::uint64_t sequence_ = 1;
};

TEST_F(SensorRedoTest, AFrameIsItsStepsRecordAndARestorePerceivesItAgain) {
  for (int i = 0; i < 3; ++i) {
    const v1::StepReply reply = StepAndExecute();
    EXPECT_GT(reply.stats().perception_seconds(), 0.0);
  }
  writer_.Flush();
  // No snapshot was stored with the steps: each carries the frame it was sent.
  auto snapshot = store_->LoadSnapshot(session_->id());
  ASSERT_TRUE(snapshot.ok());
  EXPECT_FALSE(snapshot->has_value());
  EXPECT_EQ(metrics_.Summary("snapshot").count, 0u);
  auto steps = store_->LoadStepsAfter(session_->id(), 0);
  ASSERT_TRUE(steps.ok());
  ASSERT_EQ(steps->size(), 3u);
  for (const StoredStep& s : *steps) {
    // The record is small; the frame was stored apart while the step ran.
    EXPECT_LT(s.redo.size(), 100u);
    auto redo = DecodeRedo(s.redo, s.frame);
    ASSERT_TRUE(redo.ok()) << redo.status();
    EXPECT_TRUE(redo->observation.has_sensor_frame());
    EXPECT_GT(redo->perception_seconds, 0.0);
    EXPECT_LT(s.frame.size(), redo->observation.ByteSizeLong() / 2);
    EXPECT_FALSE(s.action.empty());  // the complete row kept the record
  }
  EXPECT_EQ(metrics_.Summary("frame_write").count, 3u);
  ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal());

  // A checkpoint covers the four steps and drops their frames; snapshot plus one more frame
  // restores exactly too.
  auto stored = session_->Checkpoint(false, nullptr);
  ASSERT_TRUE(stored.ok()) << stored.status();
  EXPECT_TRUE(*stored);
  auto all = store_->LoadStepsAfter(session_->id(), 0);
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 4u);
  for (const StoredStep& s : *all) {
    EXPECT_TRUE(s.redo.empty()) << s.sequence;
    EXPECT_TRUE(s.frame.empty()) << s.sequence;
  }
  StepAndExecute();
  ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal());
}

// A server that stops at any step of a long episode (16 objects, removals, objects appearing
// and measured again from other views) restores a session that answers as the original would:
// from a snapshot alone, and from a snapshot and frames after it. Both had broken here: the
// fused map came back in another order (segmentation read it in that order), the tree came back
// with root children a reroot had not kept, and the model with moveabilities measured after
// the one the session planned with.
TEST_F(SensorRedoTest, ARestoreAtAnyStepOfALongEpisodeContinuesLikeTheOriginal) {
  store_.reset();
  registry_.reset();
  session_.reset();
  ASSERT_NO_FATAL_FAILURE(Start("table_16", v1::PLANNER_KIND_POMCP));
  for (int i = 0; i < 16; ++i) {
    if (i % 3 == 2) {
      auto stored = session_->Checkpoint(false, nullptr);
      ASSERT_TRUE(stored.ok()) << stored.status();
    }
    writer_.Flush();
    SCOPED_TRACE(fmt::format("step {}", i));
    ASSERT_NO_FATAL_FAILURE(ExpectRestoreContinuesLikeTheOriginal());
  }
}

// A step that fails after perception changed the pipeline (here: the call's deadline ran out
// during perception) leaves the session as it was: a twin that never saw the failed call
// answers the next frame the same way. The failed call's frame is another view (the robot
// elsewhere), so that what it showed perception would stay in the twin's map and tracks.
TEST_F(SensorRedoTest, AStepThatFailsAfterPerceptionChangesNothing) {
  v1::CreateSessionRequest request;
  *request.mutable_config() = robot_->config();
  request.mutable_config()->set_planner(v1::PLANNER_KIND_GPOMCP);
  request.mutable_config()->set_seed(7);
  auto twin_created = registry_->Create(Principal{}, request);
  ASSERT_TRUE(twin_created.ok()) << twin_created.status();
  std::shared_ptr<ServerSession> twin = *twin_created;
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/hidden_1.yaml");
  ASSERT_TRUE(scene.ok());
  client::SimulatedRobotOptions elsewhere_options;
  elsewhere_options.world_seed = 3;
  elsewhere_options.sensor_frames = true;
  auto elsewhere = client::SimulatedRobot::Create(*scene, elsewhere_options);
  ASSERT_TRUE(elsewhere.ok());
  v1::Action move;
  move.mutable_move_base()->set_index(2);
  (*elsewhere)->Execute(move, session_->config().planner_options());

  for (int i = 0; i < 3; ++i) {
    const v1::Observation& frame = robot_->Observe();
    if (i == 2) {
      v1::Observation other = (*elsewhere)->Observe();
      *other.mutable_robot() = frame.robot();
      other.mutable_robot()->mutable_base_pose()->CopyFrom(
          (*elsewhere)->Observe().robot().base_pose());
      StepContext rushed = Context();
      rushed.deadline = std::chrono::system_clock::now() + std::chrono::milliseconds(70);
      auto failed = twin->Step(sequence_, other, budget_, rushed);
      ASSERT_FALSE(failed.ok());
      EXPECT_EQ(failed.status().code(), absl::StatusCode::kDeadlineExceeded) << failed.status();
      EXPECT_EQ(twin->next_sequence(), sequence_);
    }
    auto from_twin = twin->Step(sequence_, frame, budget_, Context());
    ASSERT_TRUE(from_twin.ok()) << from_twin.status();
    const v1::StepReply original = StepAndExecute();
    EXPECT_EQ(from_twin->action().SerializeAsString(), original.action().SerializeAsString());
    EXPECT_EQ(from_twin->stats().tree_nodes(), original.stats().tree_nodes());
    EXPECT_EQ(Comparable(twin->Belief(false, false)), Comparable(session_->Belief(false, false)));
  }
  // The failed call did run perception: 3 steps of each session and the failed one.
  EXPECT_EQ(metrics_.Summary("perception").count, 7u);
}

}  // namespace
}  // namespace ferret::server

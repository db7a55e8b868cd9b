#include "planner/object_search/search_session.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "planner/object_search/scene_yaml.h"
#include "planner/object_search/sim/search_episode.h"
#include "tests/planner/object_search/test_workspace.h"

namespace ferret::planner::object_search {
namespace {

const std::string kSuite = std::string(FERRET_SOURCE_DIR) + "/scenes/";

MeasuredObject Seen(std::uint64_t track, const Box& box, double score) {
  MeasuredObject o;
  o.track_id = track;
  o.box = box;
  o.visible_octants = 0xFF;
  o.detection_probability = score;
  o.moveability = 0.9;
  return o;
}

class SearchSessionTest : public testing::Test {
 protected:
  std::unique_ptr<SearchSession> Make(PlannerKind kind) {
    SessionOptions o;
    o.planner = kind;
    o.pomcp.particles = 200;
    auto s = SearchSession::Create(workspace_, o, 7);
    EXPECT_TRUE(s.ok()) << s.status();
    return *std::move(s);
  }
  Workspace workspace_ = TableWorkspace();
  Box mug_ = OnTable(0.9, -0.2, 0.08, 0.08, 0.1);
};

TEST_F(SearchSessionTest, MalformedMeasurementsAreRejectedAndChangeNothing) {
  auto session = Make(PlannerKind::kGpomcp);
  Measurement good;
  good.objects.push_back(Seen(1, mug_, 0.2));
  ASSERT_TRUE(session->Step(good, StopCondition::Simulations(300)).ok());
  ASSERT_EQ(session->objects().size(), 1u);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  Measurement bad = good;
  bad.objects.push_back(Seen(2, OnTable(1.2, 0.2, 0.1, 0.1, 0.1), 0.5));
  bad.objects.back().box.center.x() = nan;
  absl::StatusOr<SessionStep> r = session->Step(bad, StopCondition::Simulations(300));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("objects[1]"), std::string::npos) << r.status();

  bad = good;
  bad.objects[0].detection_probability = 1.5;
  EXPECT_EQ(session->Step(bad, StopCondition::Simulations(300)).status().code(),
            absl::StatusCode::kInvalidArgument);
  bad = good;
  bad.config.base = 9;
  EXPECT_EQ(session->Step(bad, StopCondition::Simulations(300)).status().code(),
            absl::StatusCode::kInvalidArgument);
  bad = good;
  bad.objects[0].visible_octants = 0x100;
  EXPECT_EQ(session->Step(bad, StopCondition::Simulations(300)).status().code(),
            absl::StatusCode::kInvalidArgument);

  bad = good;
  bad.objects.push_back(Seen(1, OnTable(1.2, 0.2, 0.1, 0.1, 0.1), 0.5));  // track 1 twice
  r = session->Step(bad, StopCondition::Simulations(300));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("same track_id"), std::string::npos) << r.status();

  // More objects than a session tracks: a limit, not a malformed request.
  bad = good;
  for (int i = 0; i < kMaxObjects; ++i) {
    bad.objects.push_back(Seen(static_cast<std::uint64_t>(10 + i),
                               OnTable(0.65 + 0.03 * (i % 24), -0.5 + 0.04 * i, 0.02, 0.02, 0.05),
                               0.1));
  }
  r = session->Step(bad, StopCondition::Simulations(300));
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(r.status().message().find("at most 24"), std::string::npos) << r.status();

  EXPECT_EQ(session->objects().size(), 1u);
  EXPECT_EQ(session->steps(), 1);
  // And the session goes on.
  const absl::StatusOr<SessionStep> next = session->Step(good, StopCondition::Simulations(300));
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_EQ(session->steps(), 2);
}

TEST_F(SearchSessionTest, AssociationKeepsIdsStable) {
  auto session = Make(PlannerKind::kPomcpF);
  Measurement m;
  m.objects.push_back(Seen(0, mug_, 0.2));  // no track ids: by geometry
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  Box moved = mug_;
  moved.center.x() += 0.02;  // within the association distance
  m.objects[0].box = moved;
  m.objects.push_back(Seen(0, OnTable(1.2, 0.3, 0.07, 0.07, 0.12), 0.3));
  m.config = workspace_.initial;
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  ASSERT_EQ(session->objects().size(), 2u);
  EXPECT_EQ(session->objects()[0].id, 1u);
  EXPECT_EQ(session->objects()[0].times_seen, 2);
  EXPECT_EQ(session->objects()[0].box.center.x(), mug_.center.x());  // the first box is kept
  EXPECT_EQ(session->objects()[1].id, 2u);
}

TEST_F(SearchSessionTest, DetectionsMoveTheTargetPosterior) {
  auto session = Make(PlannerKind::kGpomcp);
  Measurement m;
  m.objects.push_back(Seen(1, mug_, 0.9));
  m.objects.push_back(Seen(2, OnTable(1.2, 0.3, 0.08, 0.08, 0.12), 0.1));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  const double first = session->TargetProbabilities()[0];
  for (int i = 0; i < 3 && !session->done(); ++i) {
    m.config = workspace_.initial;
    ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  }
  const std::vector<double> p = session->TargetProbabilities();
  EXPECT_GT(p[0], first);
  EXPECT_GT(p[0], 0.5);
  EXPECT_LT(p[1], 0.01);
}

TEST_F(SearchSessionTest, GrowingKeepsEveryReplayedVisit) {
  // A new object under the table top is seen by the robot's own perception (say, a camera on
  // the arm) but is invisible from every configuration of the model: replaying the kept
  // histories with it loses and adds nothing at the root.
  auto session = Make(PlannerKind::kGpomcp);
  Measurement m;
  m.objects.push_back(Seen(1, mug_, 0.2));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(3000)).ok());
  Box under;
  under.center = {1.0, 0.0, 0.2};
  under.extents = {0.1, 0.1, 0.1};
  m.objects.push_back(Seen(2, under, 0.2));
  const absl::StatusOr<SessionStep> st = session->Step(m, StopCondition::Simulations(1));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->new_objects, 1);
  EXPECT_GT(st->kept_visits, 0u);
  EXPECT_GT(st->replayed, 0u);
  EXPECT_EQ(st->inherited_visits, st->kept_visits);
  EXPECT_EQ(st->plan.inherited_visits, st->kept_visits);
}

TEST_F(SearchSessionTest, NewObjectsInFrontMarkReplaysApproximate) {
  auto session = Make(PlannerKind::kGpomcp);
  const Box cup = OnTable(1.2, 0.0, 0.08, 0.08, 0.12);
  Measurement m;
  m.objects.push_back(Seen(1, cup, 0.2));
  const absl::StatusOr<SessionStep> first = session->Step(m, StopCondition::Simulations(3000));
  ASSERT_TRUE(first.ok()) << first.status();
  // The robot executes the action, and from there sees a tall box between itself and the cup:
  // in the histories that looked at the cup from here, it would have hidden it.
  const ActionChoice& a = first->action;
  if (a.kind == ObjectSearchModel::Kind::kMoveBase) m.config.base = a.index;
  if (a.kind == ObjectSearchModel::Kind::kMoveHead) m.config.head = a.index;
  if (a.kind == ObjectSearchModel::Kind::kMoveLift) m.config.lift = a.index;
  m.last_action_outcome = ActionOutcome::kSucceeded;
  const Eigen::Vector3d eye = workspace_.CameraAt(m.config).position();
  const Eigen::Vector2d towards = (eye.head<2>() - cup.center.head<2>()).normalized();
  const Eigen::Vector2d at = cup.center.head<2>() + 0.12 * towards;
  const double yaw = std::atan2(towards.y(), towards.x());
  m.objects.push_back(Seen(2, OnTable(at.x(), at.y(), 0.05, 0.4, 0.4, yaw), 0.2));
  const absl::StatusOr<SessionStep> st = session->Step(m, StopCondition::Simulations(100));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->new_objects, 1);
  EXPECT_GT(st->replayed, 0u);
  EXPECT_GT(st->replayed_approximate, 0u);
  EXPECT_LE(st->replayed_approximate, st->replayed);
}

TEST(SearchEpisodeTest, EveryPlannerFindsTheTargetOnTheSuite) {
  for (const char* name : {"table_4", "hidden_1"}) {
    auto scene = LoadSceneFile(kSuite + name + ".yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    for (PlannerKind k : {PlannerKind::kGpomcp, PlannerKind::kGpomcpUcb1, PlannerKind::kPomcpF,
                          PlannerKind::kPomcp}) {
      SessionOptions o;
      o.planner = k;
      o.pomcp.particles = 300;
      const auto r = RunSearchEpisode(*scene, o, WorldOptions{}, {0.0, 1500}, 11);
      ASSERT_TRUE(r.ok()) << r.status();
      EXPECT_EQ(r->outcome, EpisodeOutcome::kFound) << name << " " << ToString(k);
      EXPECT_LE(r->steps, 30) << name << " " << ToString(k);
      if (k == PlannerKind::kGpomcp && std::string(name) == "hidden_1") {
        EXPECT_GT(r->replayed_histories, 0u);
      }
    }
  }
}

}  // namespace
}  // namespace ferret::planner::object_search

namespace ferret::planner::object_search {
namespace {

// A session restored from a snapshot takes the same next decision, with the same statistics,
// as the one that kept running: the server's crash recovery rests on this.
TEST(SearchSessionSnapshotTest, RestoredSessionTakesTheSameNextStep) {
  auto scene = LoadSceneFile(kSuite + "hidden_1.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (PlannerKind kind : {PlannerKind::kGpomcp, PlannerKind::kPomcpF}) {
    SessionOptions o;
    o.planner = kind;
    o.pomcp.particles = 200;
    auto world = MeasurementWorld::Create(*scene, WorldOptions{}, 5);
    ASSERT_TRUE(world.ok());
    auto running = SearchSession::Create(scene->workspace, o, 99);
    ASSERT_TRUE(running.ok());
    std::string snapshot;
    for (int step = 0; step < 4; ++step) {
      const Measurement m = (*world)->Observe();
      if (step == 3) {
        auto restored = SearchSession::Restore(scene->workspace, o, 99, snapshot);
        ASSERT_TRUE(restored.ok()) << restored.status();
        EXPECT_EQ((*restored)->steps(), 3);
        EXPECT_EQ((*restored)->objects().size(), (*running)->objects().size());
        EXPECT_EQ((*restored)->TargetProbabilities(), (*running)->TargetProbabilities());
        const auto a = (*running)->Step(m, StopCondition::Simulations(800));
        const auto b = (*restored)->Step(m, StopCondition::Simulations(800));
        ASSERT_TRUE(a.ok() && b.ok());
        EXPECT_EQ(b->action.action, a->action.action) << ToString(kind);
        EXPECT_EQ(b->plan.expected_value, a->plan.expected_value) << ToString(kind);
        EXPECT_EQ(b->inherited_visits, a->inherited_visits) << ToString(kind);
        EXPECT_EQ(b->new_objects, a->new_objects);
        // The restored tree is no copy of the old one: it was rebuilt from the histories.
        EXPECT_GT(b->kept_visits, 0u) << ToString(kind);
        break;
      }
      auto st = (*running)->Step(m, StopCondition::Simulations(800));
      ASSERT_TRUE(st.ok()) << st.status();
      ASSERT_FALSE(st->action.done);
      std::uint64_t track = 0;
      if (st->action.object_id != 0) {
        track = (*running)->objects()[static_cast<std::size_t>(st->action.index)].track_id;
      }
      (*world)->Execute(st->action, track);
      if (step == 2) snapshot = (*running)->Snapshot();
    }
  }
}

TEST(SearchSessionSnapshotTest, DamagedSnapshotsAreRefused) {
  const Workspace w = TableWorkspace();
  SessionOptions o;
  o.pomcp.particles = 50;
  auto session = SearchSession::Create(w, o, 1);
  ASSERT_TRUE(session.ok());
  Measurement m;
  m.objects.push_back(Seen(1, OnTable(1.0, 0.0, 0.1, 0.1, 0.1), 0.3));
  ASSERT_TRUE((*session)->Step(m, StopCondition::Simulations(100)).ok());
  const std::string good = (*session)->Snapshot();
  ASSERT_TRUE(SearchSession::Restore(w, o, 1, good).ok());
  EXPECT_EQ(SearchSession::Restore(w, o, 1, "").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SearchSession::Restore(w, o, 1, good.substr(0, good.size() / 2)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SearchSession::Restore(w, o, 1, good + "x").status().code(),
            absl::StatusCode::kInvalidArgument);
  std::string flipped = good;
  flipped[0] = static_cast<char>(flipped[0] ^ 0x55);
  EXPECT_EQ(SearchSession::Restore(w, o, 1, flipped).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::planner::object_search

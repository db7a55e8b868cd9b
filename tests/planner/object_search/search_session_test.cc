#include "planner/object_search/search_session.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "sim/scene_yaml.h"
#include "sim/search_episode.h"
#include "tests/world/test_workspace.h"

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

  EXPECT_EQ(session->objects().size(), 1u);
  EXPECT_EQ(session->steps(), 1);
  // And the session goes on.
  const absl::StatusOr<SessionStep> next = session->Step(good, StopCondition::Simulations(300));
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_EQ(session->steps(), 2);
}

// Perception ended a track with an object the robot took away: the session's object of that
// track is gone too, and the planner never acts on it again.
TEST_F(SearchSessionTest, TracksPerceptionEndedAreRemovedObjects) {
  auto session = Make(PlannerKind::kGpomcp);
  Measurement m;
  m.objects.push_back(Seen(1, mug_, 0.2));
  m.objects.push_back(Seen(2, OnTable(1.2, 0.3, 0.08, 0.08, 0.12), 0.1));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  Measurement next;
  next.config = m.config;
  // Whatever the first step chose, it took nothing away itself.
  next.last_action_outcome = ActionOutcome::kFailed;
  next.objects.push_back(m.objects[0]);
  next.gone_track_ids = {2, 77};  // 77: a track the session never had
  const absl::StatusOr<SessionStep> r = session->Step(next, StopCondition::Simulations(500));
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(session->objects().size(), 2u);
  EXPECT_FALSE(session->objects()[0].removed);
  EXPECT_TRUE(session->objects()[1].removed);
  EXPECT_FALSE(r->action.kind == ObjectSearchModel::Kind::kRemove && r->action.index == 1);
  EXPECT_FALSE(r->action.kind == ObjectSearchModel::Kind::kDeclare && r->action.index == 1);
}

// Perception that over-counts (an object split, or seen twice) must not end a search: beyond
// kMaxObjects the new objects that look most like the target are kept, the rest left out.
TEST_F(SearchSessionTest, MoreObjectsThanTrackedKeepTheLikeliestTargets) {
  auto session = Make(PlannerKind::kGpomcp);
  Measurement m;
  m.objects.push_back(Seen(1, mug_, 0.2));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  const std::uint64_t likely_track = 10 + kMaxObjects - 1;  // the last one measured
  for (int i = 0; i < kMaxObjects; ++i) {
    const std::uint64_t track = static_cast<std::uint64_t>(10 + i);
    m.objects.push_back(Seen(track,
                             OnTable(0.65 + 0.03 * (i % 24), -0.5 + 0.04 * i, 0.02, 0.02, 0.05),
                             track == likely_track ? 0.95 : 0.1));
  }
  const absl::StatusOr<SessionStep> r = session->Step(m, StopCondition::Simulations(300));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->left_out_objects, 1);
  EXPECT_EQ(r->new_objects, kMaxObjects - 1);
  ASSERT_EQ(session->objects().size(), static_cast<std::size_t>(kMaxObjects));
  EXPECT_TRUE(std::any_of(session->objects().begin(), session->objects().end(),
                          [&](const TrackedObject& o) { return o.track_id == likely_track; }));
  // Full: the next step's measurement (the same objects and one more) still plans.
  m.objects.push_back(Seen(99, OnTable(1.3, 0.4, 0.05, 0.05, 0.1), 0.9));
  const absl::StatusOr<SessionStep> again = session->Step(m, StopCondition::Simulations(300));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->left_out_objects, 2);  // the one left out before, and the new one
  EXPECT_EQ(session->objects().size(), static_cast<std::size_t>(kMaxObjects));
}

// A full session whose objects are partly gone (removed, or parts of others) makes room for
// the object that appears next: it is not left out, and the search goes on with it.
TEST_F(SearchSessionTest, AFullSessionMakesRoomFromTheObjectsThatAreGone) {
  auto session = Make(PlannerKind::kGpomcp);
  Measurement m;
  for (int i = 0; i < kMaxObjects; ++i) {
    m.objects.push_back(Seen(static_cast<std::uint64_t>(10 + i),
                             OnTable(0.65 + 0.03 * (i % 24), -0.5 + 0.04 * i, 0.02, 0.02, 0.05),
                             0.1));
  }
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  ASSERT_EQ(session->objects().size(), static_cast<std::size_t>(kMaxObjects));
  // Four of them turn out to be gone; a cup that looks like the target shows up.
  Measurement next;
  next.config = m.config;
  next.last_action_outcome = ActionOutcome::kFailed;
  for (int i = 4; i < kMaxObjects; ++i)
    next.objects.push_back(m.objects[static_cast<std::size_t>(i)]);
  next.gone_track_ids = {10, 11, 12, 13};
  next.objects.push_back(Seen(99, OnTable(1.3, 0.4, 0.07, 0.07, 0.12), 0.9));
  const absl::StatusOr<SessionStep> r = session->Step(next, StopCondition::Simulations(500));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->left_out_objects, 0);
  EXPECT_EQ(r->new_objects, 1);
  ASSERT_EQ(session->objects().size(), static_cast<std::size_t>(kMaxObjects - 3));
  for (const TrackedObject& o : session->objects()) EXPECT_FALSE(o.removed);
  EXPECT_EQ(session->objects().front().id, 5u);  // ids stay what they were
  EXPECT_EQ(session->objects().back().track_id, 99u);
  const std::vector<double> p = session->TargetProbabilities();
  EXPECT_EQ(std::max_element(p.begin(), p.end()) - p.begin(), kMaxObjects - 4);
  // The next step and a snapshot carry on from the smaller list.
  next.gone_track_ids.clear();
  ASSERT_TRUE(session->Step(next, StopCondition::Simulations(300)).ok());
  auto restored = SearchSession::Restore(workspace_, session->options(), 7, session->Snapshot());
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ((*restored)->objects().size(), session->objects().size());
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
  EXPECT_EQ(session->objects()[0].latest_box.center.x(), moved.center.x());  // acted on here
  EXPECT_EQ(session->objects()[1].id, 2u);
  // Both boxes survive a snapshot.
  auto restored = SearchSession::Restore(workspace_, session->options(), 7, session->Snapshot());
  ASSERT_TRUE(restored.ok()) << restored.status();
  EXPECT_EQ((*restored)->objects()[0].box.center.x(), mug_.center.x());
  EXPECT_EQ((*restored)->objects()[0].latest_box.center.x(), moved.center.x());
}

TEST_F(SearchSessionTest, ACupFirstSeenAsASliverTakesItsWholeBoxWhenTheModelGrows) {
  // Seen first as a 2 cm sliver beside an occluder, then whole: the sliver stays the model's
  // geometry until new objects rebuild the model, then the whole cup's box does. A thin object
  // measured thin keeps its box.
  auto session = Make(PlannerKind::kGpomcp);
  const Box sliver = OnTable(0.9, -0.2, 0.02, 0.08, 0.1);
  const Box board = OnTable(1.2, 0.3, 0.015, 0.2, 0.15);
  Measurement m;
  m.objects = {Seen(1, sliver, 0.2), Seen(2, board, 0.1)};
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  m.config = workspace_.initial;
  m.objects[0].box = mug_;
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  EXPECT_EQ(session->objects()[0].box.extents.x(), sliver.extents.x());  // no growth yet
  m.objects.push_back(Seen(3, OnTable(1.0, 0.2, 0.07, 0.07, 0.12), 0.1));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  ASSERT_EQ(session->objects().size(), 3u);
  EXPECT_EQ(session->objects()[0].box.extents.x(), mug_.extents.x());
  EXPECT_EQ(session->objects()[0].box.center.x(), mug_.center.x());
  EXPECT_EQ(session->objects()[1].box.extents.x(), board.extents.x());
  SessionOptions keep = session->options();
  keep.refresh_slabs_up_to = 0;
  auto kept = SearchSession::Create(workspace_, keep, 7);
  ASSERT_TRUE(kept.ok());
  m.objects = {Seen(1, sliver, 0.2), Seen(2, board, 0.1)};
  ASSERT_TRUE((*kept)->Step(m, StopCondition::Simulations(200)).ok());
  m.objects = {Seen(1, mug_, 0.2), Seen(2, board, 0.1),
               Seen(3, OnTable(1.0, 0.2, 0.07, 0.07, 0.12), 0.1)};
  ASSERT_TRUE((*kept)->Step(m, StopCondition::Simulations(200)).ok());
  EXPECT_EQ((*kept)->objects()[0].box.extents.x(), sliver.extents.x());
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

TEST_F(SearchSessionTest, ASmallTargetTheDetectorMissesIsNotRuledOut) {
  // An eraser and a cup, both in full view, both scored as misses view after view (a real
  // detector's lot on a few hundred pixels). With the detector's scale by size the eraser's
  // posterior barely moves; the cup, a full-size miss, is ruled out as before. Without it, the
  // eraser is ruled out as fast as the cup.
  const Box eraser = OnTable(1.2, -0.15, 0.035, 0.05, 0.02);
  const Box cup = OnTable(1.2, 0.15, 0.08, 0.08, 0.12);
  // The posterior after the first view and after four more.
  auto run = [&](double full_pixels) {
    SessionOptions o;
    o.planner = PlannerKind::kGpomcp;
    o.pomcp.particles = 200;
    o.model.detection_full_pixels = full_pixels;
    auto session = SearchSession::Create(workspace_, o, 7);
    EXPECT_TRUE(session.ok()) << session.status();
    Measurement m;
    m.objects.push_back(Seen(1, eraser, 0.4));
    m.objects.push_back(Seen(2, cup, 0.1));
    std::vector<std::vector<double>> p;
    for (int i = 0; i < 5 && !(*session)->done(); ++i) {
      m.config = workspace_.initial;
      EXPECT_TRUE((*session)->Step(m, StopCondition::Simulations(200)).ok());
      if (i == 0 || i == 4) p.push_back((*session)->TargetProbabilities());
    }
    return p;
  };
  const auto paper = run(0.0);
  const auto sized = run(1000.0);
  ASSERT_EQ(paper.size(), 2u);
  ASSERT_EQ(sized.size(), 2u);
  EXPECT_LT(paper[1][0], 1e-3 * paper[0][0]);
  EXPECT_LT(sized[1][1], 1e-3 * sized[0][1]);
  EXPECT_GT(sized[1][0], 0.1 * sized[0][0]);
}

TEST_F(SearchSessionTest, ViewsThatTellNothingAreNotTakenAgain) {
  // A table where the detector never sees anything: no view changes any probability. The
  // paper's loop keeps going back to views it has had; with avoid_revisits_after = 2, from the
  // second such step on no move returns to a configuration of the streak.
  auto run = [&](int avoid_after, int* revisits_in_streak, int* replaced) {
    SessionOptions o;
    o.planner = PlannerKind::kGpomcp;
    o.pomcp.particles = 200;
    o.avoid_revisits_after = avoid_after;
    auto session = SearchSession::Create(workspace_, o, 7);
    ASSERT_TRUE(session.ok()) << session.status();
    Measurement m;
    m.config = workspace_.initial;
    std::vector<Configuration> streak;
    for (int i = 0; i < 16 && !(*session)->done(); ++i) {
      auto st = (*session)->Step(m, StopCondition::Simulations(300));
      ASSERT_TRUE(st.ok()) << st.status();
      if (st->quiet_steps == 0) streak.clear();
      streak.push_back(m.config);
      const Configuration next = st->action.After(m.config);
      if (st->quiet_steps >= 2 && next != m.config &&
          std::find(streak.begin(), streak.end(), next) != streak.end()) {
        ++*revisits_in_streak;
      }
      if (st->avoided_revisit) ++*replaced;
      m.config = next;
    }
  };
  int paper_revisits = 0, paper_replaced = 0, revisits = 0, replaced = 0;
  run(0, &paper_revisits, &paper_replaced);
  run(2, &revisits, &replaced);
  EXPECT_GT(paper_revisits, 0);
  EXPECT_EQ(paper_replaced, 0);
  EXPECT_EQ(revisits, 0);
  EXPECT_GT(replaced, 0);
}

TEST_F(SearchSessionTest, ARestoredSessionRemembersItsQuietViews) {
  SessionOptions o;
  o.planner = PlannerKind::kGpomcp;
  o.pomcp.particles = 200;
  o.avoid_revisits_after = 2;
  auto running = SearchSession::Create(workspace_, o, 7);
  ASSERT_TRUE(running.ok()) << running.status();
  Measurement m;
  m.config = workspace_.initial;
  for (int i = 0; i < 5; ++i) {
    auto st = (*running)->Step(m, StopCondition::Simulations(300));
    ASSERT_TRUE(st.ok()) << st.status();
    m.config = st->action.After(m.config);
  }
  auto restored = SearchSession::Restore(workspace_, o, 7, (*running)->Snapshot());
  ASSERT_TRUE(restored.ok()) << restored.status();
  for (int i = 0; i < 3; ++i) {
    const auto a = (*running)->Step(m, StopCondition::Simulations(300));
    const auto b = (*restored)->Step(m, StopCondition::Simulations(300));
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(b->quiet_steps, a->quiet_steps);
    EXPECT_GE(a->quiet_steps, 5);
    EXPECT_EQ(b->avoided_revisit, a->avoided_revisit);
    EXPECT_EQ(b->action.action, a->action.action);
    m.config = a->action.After(m.config);
  }
}

// A session judging like an image-target one: a verdict needs 6 of 8 octants.
std::unique_ptr<SearchSession> MakeStrict(const Workspace& workspace) {
  SessionOptions o;
  o.planner = PlannerKind::kGpomcp;
  o.pomcp.particles = 200;
  o.model.detection_min_octants = 6;
  auto s = SearchSession::Create(workspace, o, 7);
  EXPECT_TRUE(s.ok()) << s.status();
  return *std::move(s);
}

TEST_F(SearchSessionTest, AHitCountsWhereTheMeasurementShowsWhatTheModelsBoxesHide) {
  // The wall's measured box is too large: by the model it hides the cup behind it, but the
  // detector saw the cup whole and scored it a hit, view after view. The hits count.
  const Box wall = OnTable(0.8, 0.0, 0.1, 0.3, 0.3);
  const Box cup = OnTable(1.2, 0.0, 0.08, 0.08, 0.12);
  auto session = MakeStrict(workspace_);
  Measurement m;
  m.objects.push_back(Seen(1, wall, 0.1));
  m.objects.push_back(Seen(2, cup, 0.9));
  ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  const double first = session->TargetProbabilities()[1];
  for (int i = 0; i < 2 && !session->done(); ++i) {
    m.config = workspace_.initial;
    ASSERT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
  }
  EXPECT_GT(session->TargetProbabilities()[1], 0.5);
  EXPECT_GT(session->TargetProbabilities()[1], 10 * first);
}

TEST_F(SearchSessionTest, AMissOnASliverOfAnObjectDoesNotCount) {
  // By the model the cup is in full view; the frame showed 2 of its octants (a neighbour's box
  // the model has too small) and the detector missed it. Such misses do not rule it out; the
  // same misses on a full measured view do.
  const Box cup = OnTable(1.2, 0.15, 0.08, 0.08, 0.12);
  auto run = [&](std::uint32_t measured_octants) {
    auto session = MakeStrict(workspace_);
    Measurement m;
    MeasuredObject o = Seen(1, cup, 0.1);
    o.visible_octants = measured_octants;
    m.objects.push_back(o);
    std::vector<double> p;
    for (int i = 0; i < 4 && !session->done(); ++i) {
      m.config = workspace_.initial;
      EXPECT_TRUE(session->Step(m, StopCondition::Simulations(200)).ok());
      p.push_back(session->TargetProbabilities()[0]);
    }
    return p;
  };
  const std::vector<double> sliver = run(0x03);
  const std::vector<double> whole = run(0xFF);
  ASSERT_EQ(sliver.size(), 4u);
  ASSERT_EQ(whole.size(), 4u);
  EXPECT_NEAR(sliver[3], sliver[0], 1e-9 + 0.05 * sliver[0]);
  EXPECT_LT(whole[3], 1e-2 * whole[0]);
}

// Walks two trees from their roots in step, matching action nodes by action and observation
// children by observation value, and reports the first node where visits, values or the
// approximate counts differ, or a visited child one tree has and the other lacks. Unvisited
// leaves are skipped: a rebuilt tree has one below the root's actions for every first step
// (they hold the next real step's particles), a re-rooted one only where a history went on
// in the tree. Returns the number of value nodes compared.
std::size_t ExpectSameTrees(const SearchSession::Planner& a, const SearchSession::Planner& b) {
  const SearchTree& ta = a.tree();
  const SearchTree& tb = b.tree();
  std::size_t compared = 0;
  std::vector<std::pair<NodeId, NodeId>> stack{{ta.root(), tb.root()}};
  while (!stack.empty()) {
    const auto [va, vb] = stack.back();
    stack.pop_back();
    ++compared;
    const VNode& na = ta.v(va);
    const VNode& nb = tb.v(vb);
    EXPECT_EQ(na.visits, nb.visits) << "value node " << compared;
    if (na.visits != nb.visits) return compared;
    for (std::uint32_t i = 0; i < na.num_q; ++i) {
      const QNode& qa = ta.q(na.first_q + i);
      if (qa.visits == 0) continue;  // untried: the grown model may list other actions
      const std::int64_t qb_id = tb.FindAction(vb, qa.action);
      EXPECT_GE(qb_id, 0) << "action " << qa.action << " missing below value node " << compared;
      if (qb_id < 0) return compared;
      const QNode& qb = tb.q(static_cast<std::uint32_t>(qb_id));
      EXPECT_EQ(qa.visits, qb.visits) << "action " << qa.action;
      EXPECT_EQ(qa.value, qb.value) << "action " << qa.action;
      EXPECT_EQ(qa.approximate, qb.approximate) << "action " << qa.action;
      if (qa.visits != qb.visits) return compared;
      for (NodeId c = qa.first_child; c != kNoNode; c = ta.v(c).next_sibling) {
        if (ta.v(c).visits == 0 && ta.v(c).num_q == 0) continue;
        ObservationId ob = 0;
        const bool found = b.observations().Find(a.observations().Get(ta.v(c).obs), &ob);
        const NodeId cb = found ? tb.FindChild(static_cast<std::uint32_t>(qb_id), ob) : kNoNode;
        EXPECT_NE(cb, kNoNode) << "an observation child of action " << qa.action << " is missing";
        if (cb == kNoNode) return compared;
        stack.emplace_back(c, cb);
      }
    }
  }
  return compared;
}

TEST_F(SearchSessionTest, AnInvisibleNewObjectRebuildsTheSameTree) {
  // A new object under the table top is seen by the robot's own perception (say, a camera on
  // the arm) but is invisible from every configuration of the model, so it changes no
  // observation of any stored history. And two boards covering the whole table top hold all of
  // the grid world's mass, so every particle's target is one of them: no history can have its
  // target moved to the new object either. Replaying the histories with it must then give,
  // node by node, the tree that simply following the real step keeps.
  auto grown = Make(PlannerKind::kGpomcp);
  auto kept = Make(PlannerKind::kGpomcp);  // same seed: the same first step
  Measurement m;
  m.objects.push_back(Seen(1, OnTable(1.0, -0.3, 0.8, 0.6, 0.04), 0.2));
  m.objects.push_back(Seen(2, OnTable(1.0, 0.3, 0.8, 0.6, 0.04), 0.2));
  const absl::StatusOr<SessionStep> first = grown->Step(m, StopCondition::Simulations(6000));
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(kept->Step(m, StopCondition::Simulations(6000)).ok());
  const ActionChoice& a = first->action;
  if (a.kind == ObjectSearchModel::Kind::kMoveBase) m.config.base = a.index;
  if (a.kind == ObjectSearchModel::Kind::kMoveHead) m.config.head = a.index;
  if (a.kind == ObjectSearchModel::Kind::kMoveLift) m.config.lift = a.index;
  m.last_action_outcome = ActionOutcome::kSucceeded;

  const absl::StatusOr<SessionStep> same = kept->Step(m, StopCondition::Simulations(0));
  ASSERT_TRUE(same.ok()) << same.status();
  Box under;
  under.center = {1.0, 0.0, 0.2};
  under.extents = {0.1, 0.1, 0.1};
  m.objects.push_back(Seen(3, under, 0.2));
  const absl::StatusOr<SessionStep> st = grown->Step(m, StopCondition::Simulations(0));
  ASSERT_TRUE(st.ok()) << st.status();
  EXPECT_EQ(st->new_objects, 1);
  EXPECT_EQ(same->new_objects, 0);
  ASSERT_GT(st->kept_visits, 100u);  // a subtree worth comparing
  EXPECT_EQ(st->replayed, st->kept_visits);
  EXPECT_EQ(st->replayed_approximate, 0u);
  EXPECT_EQ(st->inherited_visits, same->inherited_visits);
  const std::size_t nodes = ExpectSameTrees(grown->planner(), kept->planner());
  EXPECT_GT(nodes, 20u);
  // Both ways round: the rebuilt tree has no node the kept one lacks.
  EXPECT_EQ(ExpectSameTrees(kept->planner(), grown->planner()), nodes);
  EXPECT_EQ(st->action.action, same->action.action);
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

TEST_F(SearchSessionTest, KeepsNoParticlesInItsTreeAndPlansAsIfItDid) {
  // The session updates its belief itself, so particles at the root's children would only be
  // memory (hundreds of bytes each, up to `particles` per child).
  auto session = Make(PlannerKind::kGpomcp);
  SessionOptions o;
  o.planner = PlannerKind::kGpomcp;
  o.pomcp.particles = 200;
  EXPECT_EQ(o.pomcp.max_particles_per_node, 0);
  o.pomcp.max_particles_per_node = 200;
  auto keeping = SearchSession::Create(workspace_, o, 7);
  ASSERT_TRUE(keeping.ok()) << keeping.status();
  Measurement m;
  m.objects.push_back(Seen(1, mug_, 0.2));
  m.objects.push_back(Seen(2, OnTable(1.0, 0.3, 0.2, 0.2, 0.25), 0.1));
  for (int step = 0; step < 3; ++step) {
    const absl::StatusOr<SessionStep> a = session->Step(m, StopCondition::Simulations(4000));
    const absl::StatusOr<SessionStep> b = (*keeping)->Step(m, StopCondition::Simulations(4000));
    ASSERT_TRUE(a.ok()) << a.status();
    ASSERT_TRUE(b.ok()) << b.status();
    EXPECT_EQ(a->action.action, b->action.action) << "step " << step;
    EXPECT_EQ(a->plan.expected_value, b->plan.expected_value) << "step " << step;
    EXPECT_EQ(session->planner().particle_slots().MemoryBytes(), 0u);
    EXPECT_GT((*keeping)->planner().particle_slots().MemoryBytes(), 0u);
    if (a->action.done) break;
    if (a->action.kind == ObjectSearchModel::Kind::kMoveBase) m.config.base = a->action.index;
    if (a->action.kind == ObjectSearchModel::Kind::kMoveHead) m.config.head = a->action.index;
    if (a->action.kind == ObjectSearchModel::Kind::kMoveLift) m.config.lift = a->action.index;
    m.last_action_outcome = ActionOutcome::kSucceeded;
  }
}

TEST(SearchEpisodeTest, EveryPlannerFindsTheTargetOnTheSuite) {
  for (const char* name : {"table_4", "hidden_1"}) {
    auto scene = sim::LoadSceneFile(kSuite + name + ".yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    for (PlannerKind k : {PlannerKind::kGpomcp, PlannerKind::kGpomcpUcb1, PlannerKind::kPomcpF,
                          PlannerKind::kPomcp}) {
      SessionOptions o;
      o.planner = k;
      o.pomcp.particles = 300;
      const auto r = sim::RunSearchEpisode(*scene, o, sim::WorldOptions{}, {0.0, 1500}, 11);
      ASSERT_TRUE(r.ok()) << r.status();
      EXPECT_EQ(r->outcome, sim::EpisodeOutcome::kFound) << name << " " << ToString(k);
      EXPECT_LE(r->steps, 30) << name << " " << ToString(k);
      if (k == PlannerKind::kGpomcp && std::string(name) == "hidden_1") {
        EXPECT_GT(r->replayed_histories, 0u);
      }
    }
  }
}

TEST(TrackedObjectTest, EachFailedRemovalLowersTheBelievedMoveability) {
  TrackedObject o;
  o.moveability = 1.0;  // perception's r_move is often exactly 1
  EXPECT_DOUBLE_EQ(o.BelievedMoveability(0.5), 1.0);
  o.failed_removals = 1;
  EXPECT_DOUBLE_EQ(o.BelievedMoveability(0.5), 0.5);
  EXPECT_DOUBLE_EQ(o.BelievedMoveability(1.0), 1.0);  // 1 learns nothing
  o.failed_removals = 3;
  EXPECT_DOUBLE_EQ(o.BelievedMoveability(0.5), 0.125);
}

// hidden_1 with the front box stuck (a pick of it always fails): the robot must open the view
// another way. A session that learns nothing from failures keeps picking at the front box
// (77 tries in these three episodes, two found); one that learns tried it 5 times.
TEST(SearchEpisodeTest, ARemovalThatKeepsFailingIsGivenUp) {
  auto scene = sim::LoadSceneFile(kSuite + "hidden_1.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  scene->objects[1].heavy = true;  // cereal, in front of the cup
  sim::WorldOptions world;
  world.heavy_failure = 1.0;
  int attempts[2] = {0, 0}, found[2] = {0, 0};
  for (int learn = 0; learn < 2; ++learn) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      SessionOptions o;
      o.model.failed_removal_discount = learn ? 0.5 : 1.0;
      int tries = 0;
      std::string snapshot;
      std::vector<int> failures;
      const auto r = sim::RunSearchEpisode(
          *scene, o, world, {0.0, 2000}, seed, [&](const SessionStep& st, const SearchSession& s) {
            if (st.action.kind == ObjectSearchModel::Kind::kRemove &&
                s.objects()[static_cast<std::size_t>(st.action.index)].track_id == 2) {
              ++tries;
            }
            if (tries >= 2 && snapshot.empty()) {
              snapshot = s.Snapshot();
              for (const TrackedObject& t : s.objects()) failures.push_back(t.failed_removals);
            }
          });
      ASSERT_TRUE(r.ok()) << r.status();
      // What the session learnt survives a restart.
      if (!snapshot.empty()) {
        auto restored = SearchSession::Restore(scene->workspace, o, seed, snapshot);
        ASSERT_TRUE(restored.ok()) << restored.status();
        ASSERT_EQ((*restored)->objects().size(), failures.size());
        for (std::size_t j = 0; j < failures.size(); ++j) {
          EXPECT_EQ((*restored)->objects()[j].failed_removals, failures[j]) << j;
        }
        EXPECT_GT(*std::max_element(failures.begin(), failures.end()), 0);
      }
      attempts[learn] += tries;
      found[learn] += r->outcome == sim::EpisodeOutcome::kFound ? 1 : 0;
    }
  }
  EXPECT_LT(attempts[1], attempts[0]);
  EXPECT_LE(attempts[1], 3 * 8) << "tries on the stuck box, 3 episodes";
  EXPECT_EQ(found[1], 3);
}

}  // namespace
}  // namespace ferret::planner::object_search

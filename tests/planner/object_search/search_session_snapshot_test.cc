// SearchSession's snapshots (search_session_snapshot.cc): a restored session decides as the
// one that kept running, older versions still restore, damaged bytes are refused.
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "planner/object_search/search_session.h"
#include "sim/measurement_world.h"
#include "sim/scene_yaml.h"
#include "tests/world/test_workspace.h"

namespace ferret::planner::object_search {
namespace {

const std::string kSuite = std::string(FERRET_SOURCE_DIR) + "/scenes/";

// A session restored from a snapshot takes the same next decision, with the same statistics,
// as the one that kept running: the server's crash recovery rests on this.
TEST(SearchSessionSnapshotTest, RestoredSessionTakesTheSameNextStep) {
  auto scene = sim::LoadSceneFile(kSuite + "hidden_1.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (PlannerKind kind : {PlannerKind::kGpomcp, PlannerKind::kPomcpF}) {
    SessionOptions o;
    o.planner = kind;
    o.pomcp.particles = 200;
    auto world = sim::MeasurementWorld::Create(*scene, sim::WorldOptions{}, 5);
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

// A session on `w` after one step that saw one object.
absl::StatusOr<std::unique_ptr<SearchSession>> SteppedSession(const Workspace& w,
                                                              const SessionOptions& o) {
  auto session = SearchSession::Create(w, o, 1);
  if (!session.ok()) return session.status();
  Measurement m;
  MeasuredObject seen;
  seen.track_id = 1;
  seen.box = OnTable(1.0, 0.0, 0.1, 0.1, 0.1);
  seen.visible_octants = 0xFF;
  seen.detection_probability = 0.3;
  seen.moveability = 0.9;
  m.objects.push_back(seen);
  if (auto st = (*session)->Step(m, StopCondition::Simulations(100)); !st.ok()) return st.status();
  return session;
}

// A snapshot of a session after its first step (SteppedSession) as `version` wrote it: the
// version follows the 8-byte magic, little-endian; version 6 added the closing quiet streak
// (the steps, P(target) per object and elsewhere, the one configuration viewed from), version
// 5 before it the failed-removal counts (a count and one int32 per object).
std::string AsVersion(const SearchSession& s, char version) {
  std::string old = s.Snapshot();
  EXPECT_EQ(old[8], 6);
  old[8] = version;
  const std::size_t n = s.objects().size();
  if (version < 6) old.resize(old.size() - (4 + 8 + (8 * (n + 1)) + 8 + 12));
  if (version < 5) old.resize(old.size() - (8 + 4 * n));
  return old;
}

// Version 4 held the grid world as one log-odds per cell and no failed removals, version 5 no
// quiet streak. On a table whose footprint is the whole workspace every cell has exactly one
// level, so a version-6 snapshot relabelled as an older version without what came after it is
// a genuine snapshot of that version: it restores to the same belief.
TEST(SearchSessionSnapshotTest, OlderSnapshotsStillRestore) {
  const Workspace w = TableWorkspace();
  SessionOptions o;
  o.pomcp.particles = 50;
  auto session = SteppedSession(w, o);
  ASSERT_TRUE(session.ok()) << session.status();
  ASSERT_EQ((*session)->grid().num_level_cells(),
            static_cast<std::size_t>((*session)->grid().rows() * (*session)->grid().cols()));
  for (char version : {4, 5}) {
    std::string old = AsVersion(**session, version);
    auto restored = SearchSession::Restore(w, o, 1, old);
    ASSERT_TRUE(restored.ok()) << restored.status();
    EXPECT_EQ((*restored)->grid().Probabilities(), (*session)->grid().Probabilities());
    EXPECT_EQ((*restored)->TargetProbabilities(), (*session)->TargetProbabilities());
    old[8] = static_cast<char>(version + 1);  // the next version without its closing bytes
    EXPECT_EQ(SearchSession::Restore(w, o, 1, old).status().code(),
              absl::StatusCode::kInvalidArgument)
        << int{version};
  }
  EXPECT_EQ(SearchSession::Restore(w, o, 1, AsVersion(**session, 7)).status().code(),
            absl::StatusCode::kInvalidArgument);  // from the future
}

TEST(SearchSessionSnapshotTest, DamagedSnapshotsAreRefused) {
  const Workspace w = TableWorkspace();
  SessionOptions o;
  o.pomcp.particles = 50;
  auto session = SteppedSession(w, o);
  ASSERT_TRUE(session.ok()) << session.status();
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

// Every byte of a snapshot set to values a damaged disk or a fuzzer would write (the fuzz
// findings: a history step's bool that is neither 0 nor 1, configuration indices and object
// bits past the workspace's): each restore fails cleanly or gives a session that steps.
TEST(SearchSessionSnapshotTest, NoDamagedByteBreaksARestore) {
  const Workspace w = TableWorkspace();
  SessionOptions o;
  o.pomcp.particles = 20;
  auto session = SteppedSession(w, o);
  ASSERT_TRUE(session.ok()) << session.status();
  const std::string good = (*session)->Snapshot();
  Measurement m;
  m.config = w.initial;
  int restored = 0;
  int refused = 0;
  // Each byte of the header, objects and grid, then a stride through states and histories.
  for (std::size_t i = 0; i < good.size(); i += i < 1024 ? 1 : 331) {
    for (const unsigned char value : {0x00, 0x7F, 0x80, 0xFF, 0x0D}) {
      std::string damaged = good;
      damaged[i] = static_cast<char>(value);
      auto r = SearchSession::Restore(w, o, 1, damaged);
      if (!r.ok()) {
        EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << i;
        ++refused;
        continue;
      }
      ++restored;
      EXPECT_TRUE((*r)->Step(m, StopCondition::Simulations(10)).ok()) << i;
    }
  }
  EXPECT_GT(refused, 0);
  EXPECT_GT(restored, 0);
}

}  // namespace
}  // namespace ferret::planner::object_search

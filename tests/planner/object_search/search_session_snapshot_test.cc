// SearchSession's snapshots (search_session_snapshot.cc): a restored session decides as the
// one that kept running, older versions still restore, damaged bytes are refused.
#include <algorithm>
#include <functional>
#include <memory>
#include <string>

#include <fmt/format.h>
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

// Every node of a session's (first) tree as text: visits, values to the bit, the particles a
// node holds, children in the order of their observations' bytes (node ids and observation ids
// may differ between two equal trees).
std::string TreeText(const SearchSession& session) {
  const SearchSession::Planner& planner = session.planner();
  const SearchTree& tree = planner.tree(0);
  const auto bytes = [](const auto& value) {
    return std::string(reinterpret_cast<const char*>(&value), sizeof(value));
  };
  std::function<std::string(NodeId)> text = [&](NodeId id) {
    const VNode& v = tree.v(id);
    std::string out = fmt::format("(v{} q{}", v.visits, v.num_q);
    if (v.particle_slot >= 0) {
      std::vector<std::string> states;
      planner.particle_slots(0).ForEach(v.particle_slot,
                                        [&](const SearchState& s) { states.push_back(bytes(s)); });
      out += fmt::format(" p{}:{}", states.size(),
                         std::hash<std::string>{}(fmt::format("{}", fmt::join(states, "|"))));
    }
    for (std::uint32_t i = 0; i < v.num_q; ++i) {
      const QNode& q = tree.q(v.first_q + i);
      out += fmt::format(" [a{} n{} {:a} x{}", q.action, q.visits, q.value, q.approximate);
      std::vector<std::pair<std::string, NodeId>> children;
      for (NodeId c = q.first_child; c != kNoNode; c = tree.v(c).next_sibling) {
        children.emplace_back(bytes(planner.observations(0).Get(tree.v(c).obs)), c);
      }
      std::sort(children.begin(), children.end());
      for (const auto& [observation, c] : children) {
        out += fmt::format(" o{}{}", std::hash<std::string>{}(observation), text(c));
      }
      out += "]";
    }
    return out + ")";
  };
  return text(tree.root());
}

// A session restored at any step of a long episode (16 objects, removals, new objects) holds
// the tree the running one holds, node for node, and takes the same next step. The tree is
// rebuilt from the recorded histories: those a reroot kept must not make root children or
// particles there, as the running session's reroot did not; and the model is the one the
// session planned with, not one of the objects' latest moveabilities.
TEST(SearchSessionSnapshotTest, ARestoreAtEveryStepRebuildsTheSameTree) {
  auto scene = sim::LoadSceneFile(kSuite + "table_16.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  for (PlannerKind kind : {PlannerKind::kPomcp, PlannerKind::kGpomcp}) {
    SessionOptions o;
    o.planner = kind;
    auto world = sim::MeasurementWorld::Create(*scene, sim::WorldOptions{}, 3);
    ASSERT_TRUE(world.ok());
    auto running = SearchSession::Create(scene->workspace, o, 99);
    ASSERT_TRUE(running.ok());
    for (int step = 0; step < 20; ++step) {
      SCOPED_TRACE(fmt::format("{} step {}", ToString(kind), step));
      Measurement m = (*world)->Observe();
      // Moveability as perception estimates it, different from view to view (here: one object
      // judged immovable every other step); the model is rebuilt only when objects appear,
      // with the values of that step.
      if (step % 2 == 1 && !m.objects.empty()) m.objects[0].moveability = 0.0;
      auto restored = SearchSession::Restore(scene->workspace, o, 99, (*running)->Snapshot());
      ASSERT_TRUE(restored.ok()) << restored.status();
      ASSERT_EQ(TreeText(**restored), TreeText(**running));
      ASSERT_EQ((*restored)->Snapshot(), (*running)->Snapshot());
      const auto a = (*running)->Step(m, StopCondition::Simulations(300));
      const auto b = (*restored)->Step(m, StopCondition::Simulations(300));
      ASSERT_TRUE(a.ok() && b.ok());
      ASSERT_EQ(b->action.action, a->action.action);
      ASSERT_EQ(b->plan.expected_value, a->plan.expected_value);
      ASSERT_EQ(b->plan.tree_nodes, a->plan.tree_nodes);
      if (a->action.done) break;
      std::uint64_t track = 0;
      if (a->action.object_id != 0) {
        track = (*running)->objects()[static_cast<std::size_t>(a->action.index)].track_id;
      }
      (*world)->Execute(a->action, track);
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
// version follows the 8-byte magic, little-endian; version 7 added the model's objects (a count,
// then a box of 7 doubles and a moveability each; the same as the objects' after a first step)
// and the rerooted history counts (one uint64 per search thread; 0 after a first step),
// version 6 before it the quiet
// streak (the steps, P(target) per object and elsewhere, the one configuration viewed from),
// version 5 the failed-removal counts (a count and one int32 per object).
std::string AsVersion(const SearchSession& s, char version) {
  std::string old = s.Snapshot();
  EXPECT_EQ(old[8], 7);
  old[8] = version;
  const std::size_t n = s.objects().size();
  if (version < 7) {
    old.resize(old.size() - 8 * static_cast<std::size_t>(s.planner().threads()) - (8 + 64 * n));
  }
  if (version < 6) old.resize(old.size() - (4 + 8 + (8 * (n + 1)) + 8 + 12));
  if (version < 5) old.resize(old.size() - (8 + 4 * n));
  return old;
}

// Version 4 held the grid world as one log-odds per cell and no failed removals, version 5 no
// quiet streak. On a table whose footprint is the whole workspace every cell has exactly one
// level, so the current snapshot relabelled as an older version without what came after it is
// a genuine snapshot of that version: it restores to the same belief.
TEST(SearchSessionSnapshotTest, OlderSnapshotsStillRestore) {
  const Workspace w = TableWorkspace();
  SessionOptions o;
  o.pomcp.particles = 50;
  auto session = SteppedSession(w, o);
  ASSERT_TRUE(session.ok()) << session.status();
  ASSERT_EQ((*session)->grid().num_level_cells(),
            static_cast<std::size_t>((*session)->grid().rows() * (*session)->grid().cols()));
  for (char version : {4, 5, 6}) {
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
  EXPECT_EQ(SearchSession::Restore(w, o, 1, AsVersion(**session, 8)).status().code(),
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

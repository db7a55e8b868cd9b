#include "planner/pomcp.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "planner/domains/rocksample.h"
#include "planner/domains/tag.h"
#include "planner/domains/tiger.h"
#include "tests/planner/fake_clock.h"

namespace ferret::planner {
namespace {

using domains::RockSample;
using domains::Tag;
using domains::Tiger;

template <typename M>
std::vector<typename M::State> Prior(const M& model, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<typename M::State> particles;
  particles.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) particles.push_back(model.SampleInitialState(rng));
  return particles;
}

TEST(PomcpTest, SameSeedGivesTheSameTreeAndAction) {
  const RockSample model(7, 8);
  for (int threads : {1, 2}) {
    PomcpOptions o;
    o.threads = threads;
    Pomcp<RockSample> a(model, o, 99), b(model, o, 99), c(model, o, 100);
    a.Reset(Prior(model, 500, 1));
    b.Reset(Prior(model, 500, 1));
    c.Reset(Prior(model, 500, 1));
    const PlanResult ra = a.Plan(StopCondition::Simulations(3000));
    const PlanResult rb = b.Plan(StopCondition::Simulations(3000));
    const PlanResult rc = c.Plan(StopCondition::Simulations(3000));
    EXPECT_EQ(ra.action, rb.action);
    EXPECT_EQ(ra.stats.simulations, 3000u);
    EXPECT_EQ(ra.stats.tree_nodes, rb.stats.tree_nodes);
    ASSERT_EQ(ra.root.size(), rb.root.size());
    for (std::size_t i = 0; i < ra.root.size(); ++i) {
      EXPECT_EQ(ra.root[i].visits, rb.root[i].visits);
      EXPECT_EQ(ra.root[i].value, rb.root[i].value);
    }
    // Another seed grows another tree (the check that the comparison above can fail).
    EXPECT_NE(ra.stats.tree_nodes, rc.stats.tree_nodes) << threads;
  }
}

TEST(PomcpTest, InjectedClockEndsTheSearchAtTheDeadline) {
  const RockSample model(7, 8);
  Pomcp<RockSample> planner(model, PomcpOptions{}, 1);
  planner.Reset(Prior(model, 100, 1));
  const FakeClock clock(0.001);  // every reading moves time by 1 ms
  const PlanResult r = planner.Plan(StopCondition::Seconds(0.05, clock));
  EXPECT_EQ(r.stats.termination, Termination::kDeadline);
  // One reading per simulation (and one per 64 rollout steps), plus the one that set the
  // deadline: at most 50 ms / 1 ms.
  EXPECT_GE(r.stats.simulations, 10u);
  EXPECT_LE(r.stats.simulations, 50u);
  EXPECT_NE(r.action, kNoAction);
}

// A model whose rollouts never end by themselves: one action, no terminal state, no reward.
struct Endless {
  struct State {
    int t = 0;
  };
  using Observation = std::uint8_t;
  int NumActions() const { return 1; }
  double Discount() const { return 1.0; }
  RewardRange Rewards() const { return {0.0, 1.0}; }
  StepOutcome<Observation> Step(State& s, Action, Rng&) const {
    ++s.t;
    return {0, 0.0, false};
  }
  void LegalActions(const State&, ActionList& out) const { out.push_back(0); }
  void PreferredActions(const State&, ActionList&) const {}
  Action RolloutAction(const State&, Rng&, bool) const { return 0; }
};

// Depth limits of a billion steps: the deadline still ends the search, inside its rollout.
TEST(PomcpTest, ARolloutWithoutEndStopsAtTheDeadline) {
  const Endless model;
  PomcpOptions o;
  o.max_depth = 1 << 30;
  o.rollout_max_depth = 1 << 30;
  o.rollout_min_discount = 0.0;
  Pomcp<Endless> planner(model, o, 1);
  planner.Reset(std::vector<Endless::State>(10));
  const FakeClock clock(0.001);
  const PlanResult r = planner.Plan(StopCondition::Seconds(0.05, clock));
  EXPECT_EQ(r.stats.termination, Termination::kDeadline);
  EXPECT_TRUE(r.stats.rollout_cut);
  EXPECT_LE(r.stats.simulations, 50u);
}

TEST(PomcpTest, NodeBudgetIsRespectedAndReported) {
  const RockSample model(7, 8);
  PomcpOptions o;
  o.node_budget = 300;
  Pomcp<RockSample> planner(model, o, 3);
  planner.Reset(Prior(model, 200, 1));
  const PlanResult r = planner.Plan(StopCondition::Simulations(5000));
  EXPECT_LE(r.stats.tree_nodes, 300u);
  EXPECT_TRUE(r.stats.node_budget_reached);
  EXPECT_EQ(r.stats.simulations, 5000u);  // the search goes on with rollouts at the leaves
  EXPECT_NE(r.action, kNoAction);

  PomcpOptions roomy;
  Pomcp<RockSample> unconstrained(model, roomy, 3);
  unconstrained.Reset(Prior(model, 200, 1));
  EXPECT_FALSE(unconstrained.Plan(StopCondition::Simulations(5000)).stats.node_budget_reached);
}

TEST(PomcpTest, TreeReuseKeepsTheMatchingSubtreeWithItsCounts) {
  const Tiger model;
  PomcpOptions o;
  o.particles = 200;
  Pomcp<Tiger> planner(model, o, 5);
  planner.Reset(Prior(model, 200, 2));
  planner.Plan(StopCondition::Simulations(20000));
  const SearchTree& before = planner.tree();
  const std::int64_t q = before.FindAction(before.root(), Tiger::kListen);
  ASSERT_GE(q, 0);
  ObservationId oid;
  ASSERT_TRUE(planner.observations().Find(Tiger::kHearLeft, &oid));
  const NodeId child = before.FindChild(static_cast<std::uint32_t>(q), oid);
  ASSERT_NE(child, kNoNode);
  const std::uint32_t child_visits = before.v(child).visits;
  const VNode& c = before.v(child);
  std::vector<std::uint32_t> child_action_visits;
  for (std::uint32_t i = 0; i < c.num_q; ++i) {
    child_action_visits.push_back(before.q(c.first_q + i).visits);
  }
  ASSERT_GT(child_visits, 1000u);

  UpdateStats us;
  ASSERT_TRUE(planner.Update(Tiger::kListen, Tiger::kHearLeft, &us).ok());
  EXPECT_EQ(us.inherited_visits, child_visits);
  const SearchTree& after = planner.tree();
  const VNode& root = after.v(after.root());
  EXPECT_EQ(root.visits, child_visits);
  ASSERT_EQ(root.num_q, child_action_visits.size());
  for (std::uint32_t i = 0; i < root.num_q; ++i) {
    EXPECT_EQ(after.q(root.first_q + i).visits, child_action_visits[i]);
  }
  const PlanResult next = planner.Plan(StopCondition::Simulations(100));
  EXPECT_EQ(next.stats.inherited_visits, child_visits);

  PomcpOptions fresh = o;
  fresh.reuse_tree = false;
  Pomcp<Tiger> no_reuse(model, fresh, 5);
  no_reuse.Reset(Prior(model, 200, 2));
  no_reuse.Plan(StopCondition::Simulations(20000));
  ASSERT_TRUE(no_reuse.Update(Tiger::kListen, Tiger::kHearLeft, &us).ok());
  EXPECT_EQ(us.inherited_visits, 0u);
  EXPECT_EQ(no_reuse.tree().v(no_reuse.tree().root()).visits, 0u);
}

TEST(PomcpTest, DepletionIsReportedAndRefilledByRejectionSampling) {
  const Tiger model;
  PomcpOptions o;
  o.particles = 1000;
  Pomcp<Tiger> planner(model, o, 7);
  planner.Reset(Prior(model, 1000, 3));
  planner.Plan(StopCondition::Simulations(300));  // far fewer than 1000 particles per child
  UpdateStats us;
  ASSERT_TRUE(planner.Update(Tiger::kListen, Tiger::kHearRight, &us).ok());
  EXPECT_TRUE(us.depleted);
  EXPECT_LT(us.from_tree, 1000);
  EXPECT_GT(us.from_rejection, 0);
  EXPECT_EQ(us.particles, us.from_tree + us.from_rejection + us.from_reinvigoration);
  EXPECT_EQ(us.particles, 1000);
  // The belief moved towards "tiger right": 85 % of the particles, give or take.
  int right = 0;
  for (const Tiger::State& s : planner.belief()) right += s.tiger_left ? 0 : 1;
  EXPECT_NEAR(right / 1000.0, 0.85, 0.05);
}

TEST(PomcpTest, WithoutKeptParticlesTheSearchIsTheSameAndUpdateSamplesAfresh) {
  const Tiger model;
  PomcpOptions keep;
  keep.particles = 500;
  PomcpOptions none = keep;
  none.max_particles_per_node = 0;
  Pomcp<Tiger> a(model, keep, 9);
  Pomcp<Tiger> b(model, none, 9);
  a.Reset(Prior(model, 500, 3));
  b.Reset(Prior(model, 500, 3));
  const PlanResult pa = a.Plan(StopCondition::Simulations(5000));
  const PlanResult pb = b.Plan(StopCondition::Simulations(5000));
  EXPECT_EQ(pa.action, pb.action);
  EXPECT_EQ(pa.stats.expected_value, pb.stats.expected_value);
  EXPECT_EQ(a.tree().num_nodes(), b.tree().num_nodes());
  EXPECT_GT(a.particle_slots().MemoryBytes(), 0u);
  EXPECT_EQ(b.particle_slots().MemoryBytes(), 0u);
  UpdateStats ua, ub;
  ASSERT_TRUE(a.Update(Tiger::kListen, Tiger::kHearRight, &ua).ok());
  ASSERT_TRUE(b.Update(Tiger::kListen, Tiger::kHearRight, &ub).ok());
  EXPECT_GT(ua.from_tree, 0);
  EXPECT_EQ(ub.from_tree, 0);
  EXPECT_EQ(ub.from_rejection, 500);
  // The same posterior either way: "tiger right" for about 85 % of the particles.
  int right = 0;
  for (const Tiger::State& s : b.belief()) right += s.tiger_left ? 0 : 1;
  EXPECT_NEAR(right / 500.0, 0.85, 0.06);
}

TEST(PomcpTest, AnImpossibleObservationFailsAndChangesNothing) {
  const Tag model;
  PomcpOptions o;
  o.particles = 100;
  Pomcp<Tag> planner(model, o, 11);
  std::vector<Tag::State> belief;
  Rng rng(4);
  belief.reserve(100);
  for (int i = 0; i < 100; ++i) belief.push_back(model.SampleBeliefGiven({0, 0}, rng));
  planner.Reset(belief);
  planner.Plan(StopCondition::Simulations(500));
  const std::size_t nodes = planner.tree().num_nodes();
  // Moving north from cell 0 reaches cell 10; "I am in cell 28" cannot happen.
  UpdateStats us;
  const absl::Status s = planner.Update(Tag::kNorth, 28, &us);
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("depleted"), std::string::npos) << s;
  EXPECT_EQ(planner.belief().size(), 100u);
  EXPECT_EQ(planner.belief()[0].robot, 0);
  EXPECT_EQ(planner.tree().num_nodes(), nodes);
}

TEST(PomcpTest, TigerDecisionsMatchValueIteration) {
  // Value iteration gives the optimal action after every count of heard "left"s; the planner,
  // reusing its tree along the way, must take the same decisions while the tiger keeps being
  // heard on the left, and finally open the right door.
  const Tiger model;
  PomcpOptions o;
  o.particles = 2000;
  o.rollout_knowledge = Knowledge::kPreferred;
  o.expand_count = 20;
  o.exploration = 30.0;
  Pomcp<Tiger> planner(model, o, 2024);
  planner.Reset(Prior(model, 2000, 9));
  int heard = 0;
  for (;; ++heard) {
    ASSERT_LE(heard, 10) << "never opened";
    const domains::TigerValues exact = domains::TigerValueIteration(heard);
    const PlanResult r = planner.Plan(StopCondition::Simulations(100000));
    ASSERT_EQ(r.action, exact.best()) << "after hearing left " << heard << " times";
    if (r.action != Tiger::kListen) break;
    ASSERT_TRUE(planner.Update(Tiger::kListen, Tiger::kHearLeft, nullptr).ok());
  }
  EXPECT_EQ(domains::TigerValueIteration(heard).best(), Tiger::kOpenRight);
  EXPECT_GE(heard, 2);  // the optimal policy listens at least twice
}

TEST(PomcpTest, TigerRootValuesMatchValueIteration) {
  // The bar: after 100k simulations the root action values are within 5 % of value
  // iteration's. UCB's Monte Carlo means are not (the mean of "listen" includes every
  // exploratory action below it, and the -45 actions get a few dozen visits); the
  // exploration-free values are, with enough particles that the belief itself is within a few
  // percent of uniform (2,000 leave the opening values up to 7 % off on some seeds) and enough
  // exploration that the listening subtree's frontier is visited. Measured with
  // ferret-planbench on the same settings: 80 of 80 seeds within 5 % on all three actions
  // (listen 3.61-3.84 against 3.77, opening -43.5 to -46.5 against -45); with exploration 30
  // and 10 visits per greedy node 14 of 16, with exploration 10 none.
  const Tiger model;
  const domains::TigerValues exact = domains::TigerValueIteration();
  PomcpOptions o;
  o.particles = 10000;
  o.rollout_knowledge = Knowledge::kPreferred;
  o.expand_count = 20;
  o.exploration = 60.0;
  o.greedy_values = true;
  o.greedy_min_visits = 5;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    Pomcp<Tiger> planner(model, o, seed);
    planner.Reset(Prior(model, o.particles, 100 + seed));
    const PlanResult r = planner.Plan(StopCondition::Simulations(100000));
    EXPECT_EQ(r.action, Tiger::kListen) << "seed " << seed;
    ASSERT_EQ(r.greedy.size(), 3u);
    for (const ActionValue& a : r.greedy) {
      const double truth = a.action == Tiger::kListen     ? exact.listen
                           : a.action == Tiger::kOpenLeft ? exact.open_left
                                                          : exact.open_right;
      EXPECT_NEAR(a.value, truth, 0.05 * std::abs(truth))
          << "seed " << seed << " action " << a.action;
    }
    // And the UCB mean of listening is the worse estimate, which is why the greedy values
    // exist.
    auto listen = [](const std::vector<ActionValue>& values) {
      return std::find_if(values.begin(), values.end(),
                          [](const ActionValue& a) { return a.action == Tiger::kListen; })
          ->value;
    };
    EXPECT_LT(std::abs(listen(r.greedy) - exact.listen), std::abs(listen(r.root) - exact.listen))
        << "seed " << seed;
  }
}

TEST(PomcpTest, RockSampleTinyInstanceFollowsTheOptimalSequence) {
  // One rock under the rover on a 1x1 grid: the check is exact at distance 0, so the optimal
  // policy is check; then sample if good; then leave east.
  const RockSample model(1, 1);
  ASSERT_EQ(model.rocks()[0].x, 0);
  PomcpOptions o;
  o.particles = 500;
  for (bool valuable : {true, false}) {
    Pomcp<RockSample> planner(model, o, 17);
    planner.Reset(Prior(model, 500, 5));
    PlanResult r = planner.Plan(StopCondition::Simulations(5000));
    ASSERT_EQ(r.action, RockSample::kFirstCheck);
    const RockSample::Observation seen = valuable ? RockSample::kGood : RockSample::kBad;
    ASSERT_TRUE(planner.Update(r.action, seen, nullptr).ok());
    r = planner.Plan(StopCondition::Simulations(5000));
    if (valuable) {
      EXPECT_EQ(r.action, RockSample::kSample);
      ASSERT_TRUE(planner.Update(r.action, RockSample::kNone, nullptr).ok());
      r = planner.Plan(StopCondition::Simulations(5000));
    }
    EXPECT_EQ(r.action, RockSample::kEast) << "valuable=" << valuable;
  }
}

TEST(PomcpTest, TrajectoriesRecordEverySimulationAndFollowTheRealStep) {
  const Tiger model;
  PomcpOptions o;
  o.particles = 300;
  o.record_trajectories = true;
  o.record_states = true;
  Pomcp<Tiger> planner(model, o, 21);
  planner.Reset(Prior(model, 300, 6));
  const PlanResult r = planner.Plan(StopCondition::Simulations(2000));
  const auto& store = planner.trajectories();
  ASSERT_EQ(store.size(), 2000u);
  EXPECT_EQ(r.stats.trajectories, 2000u);
  EXPECT_GT(r.stats.trajectory_bytes, 0u);
  for (std::size_t i = 0; i < store.size(); ++i) {
    const auto& t = store.trajectory(i);
    ASSERT_GE(t.num_steps, 1u);
    ASSERT_GE(t.tree_steps, 1u);  // the root's action is always a tree step
    ASSERT_LE(t.tree_steps, t.num_steps);
    for (std::uint32_t k = 0; k + 1 < t.num_steps; ++k) ASSERT_FALSE(store.step(t, k).terminal);
  }
  UpdateStats us;
  ASSERT_TRUE(planner.Update(Tiger::kListen, Tiger::kHearLeft, &us).ok());
  // What is kept is exactly the simulations that went through the new root.
  EXPECT_EQ(planner.trajectories().size(), us.inherited_visits);
}

TEST(PomcpTest, TrajectoryBudgetStopsRecording) {
  const RockSample model(7, 8);
  PomcpOptions o;
  o.record_trajectories = true;
  o.trajectory_budget_bytes = std::size_t{64} * 1024;
  Pomcp<RockSample> planner(model, o, 1);
  planner.Reset(Prior(model, 100, 1));
  const PlanResult r = planner.Plan(StopCondition::Simulations(5000));
  EXPECT_TRUE(r.stats.trajectory_budget_reached);
  EXPECT_LT(r.stats.trajectories, 5000u);
  EXPECT_LT(r.stats.trajectory_bytes, 80u * 1024);
  EXPECT_EQ(r.stats.simulations, 5000u);
}

}  // namespace
}  // namespace ferret::planner

namespace ferret::planner {
namespace {

// Rebuilding a tree from its own recorded histories, unchanged, must give the same tree: the
// replay machinery adds nothing and loses nothing (the GPOMCP reuse rests on it).
TEST(PomcpRebuildTest, ReplayingUnchangedHistoriesReproducesTheTree) {
  const Tiger model;
  PomcpOptions o;
  o.particles = 300;
  o.record_trajectories = true;
  Pomcp<Tiger> original(model, o, 31);
  std::vector<Tiger::State> belief = Prior(model, 300, 8);
  original.Reset(belief);
  original.Plan(StopCondition::Simulations(5000));

  using Planner = Pomcp<Tiger>;
  std::vector<std::vector<Planner::Replay>> replays(1);
  const auto& store = original.trajectories();
  for (std::size_t i = 0; i < store.size(); ++i) {
    const auto& t = store.trajectory(i);
    Planner::Replay r{store.start_state(t), {}};
    for (std::uint32_t k = 0; k < t.num_steps; ++k) {
      const auto& st = store.step(t, k);
      r.steps.push_back({st.observation, st.reward, st.action, st.in_tree, st.terminal, false});
    }
    replays[0].push_back(std::move(r));
  }
  Planner rebuilt(model, o, 99);  // another seed: nothing may be drawn at random
  const Planner::RebuildStats rs = rebuilt.Rebuild(belief, replays);
  EXPECT_EQ(rs.replayed, 5000u);
  EXPECT_EQ(rs.approximate, 0u);

  const SearchTree& a = original.tree();
  const SearchTree& b = rebuilt.tree();
  EXPECT_EQ(b.num_vnodes(), a.num_vnodes());
  EXPECT_EQ(b.num_qnodes(), a.num_qnodes());
  EXPECT_EQ(b.v(b.root()).visits, a.v(a.root()).visits);
  const VNode& ra = a.v(a.root());
  for (std::uint32_t i = 0; i < ra.num_q; ++i) {
    const QNode& qa = a.q(ra.first_q + i);
    const std::int64_t qb = b.FindAction(b.root(), qa.action);
    ASSERT_GE(qb, 0);
    EXPECT_EQ(b.q(static_cast<std::uint32_t>(qb)).visits, qa.visits);
    EXPECT_NEAR(b.q(static_cast<std::uint32_t>(qb)).value, qa.value, 1e-9);
    EXPECT_EQ(b.q(static_cast<std::uint32_t>(qb)).approximate, 0u);
  }
  // Planning on goes from the rebuilt tree as from the original one.
  EXPECT_EQ(rebuilt.Plan(StopCondition::Simulations(1000)).stats.inherited_visits,
            a.v(a.root()).visits);
}

TEST(PomcpRebuildTest, ApproximateReplaysRaiseTheBeliefDistanceBonus) {
  const Tiger model;
  PomcpOptions o;
  o.particles = 100;
  o.belief_distance_weight = 1000.0;
  using Planner = Pomcp<Tiger>;
  Planner planner(model, o, 3);
  // 100 histories of "open left" marked approximate, 100 of "listen" exact.
  std::vector<std::vector<Planner::Replay>> replays(1);
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    Tiger::State s = model.SampleInitialState(rng);
    replays[0].push_back(
        {s, {{Tiger::kNothing, s.tiger_left ? -100.0 : 10.0, Tiger::kOpenLeft, true, true, true}}});
    replays[0].push_back({s, {{Tiger::kHearLeft, -1.0, Tiger::kListen, true, false, false}}});
  }
  planner.Rebuild(Prior(model, 100, 2), replays);
  const SearchTree& t = planner.tree();
  const std::int64_t open = t.FindAction(t.root(), Tiger::kOpenLeft);
  ASSERT_GE(open, 0);
  EXPECT_EQ(t.q(static_cast<std::uint32_t>(open)).approximate, 100u);
  // With a large C_b the next simulations revisit the approximately known action first.
  const std::uint32_t before = t.q(static_cast<std::uint32_t>(open)).visits;
  planner.Plan(StopCondition::Simulations(50));
  const SearchTree& t2 = planner.tree();
  EXPECT_GT(t2.q(static_cast<std::uint32_t>(t2.FindAction(t2.root(), Tiger::kOpenLeft))).visits,
            before + 40);
}

}  // namespace
}  // namespace ferret::planner

#include "planner/object_search/object_search_model.h"

#include <gtest/gtest.h>

#include "planner/pomcp.h"
#include "tests/world/test_workspace.h"

namespace ferret::planner::object_search {
namespace {

class ObjectSearchModelTest : public testing::Test {
 protected:
  // Seen from the front pose (camera at x ~ 0.1), `near` stands in front of `far`.
  ObjectSearchModel Make(std::vector<KnownObject> objects, const ModelOptions& options = {}) {
    auto m = ObjectSearchModel::Create(workspace_, std::move(objects), options);
    EXPECT_TRUE(m.ok()) << m.status();
    return *std::move(m);
  }
  Workspace workspace_ = TableWorkspace();
  KnownObject near_{OnTable(0.8, 0.0, 0.1, 0.3, 0.3), 0.9};
  KnownObject far_{OnTable(1.2, 0.0, 0.08, 0.08, 0.12), 0.9};
};

TEST_F(ObjectSearchModelTest, AnObjectBehindAnotherIsHiddenUntilTheOtherIsRemoved) {
  const ObjectSearchModel m = Make({near_, far_});
  SearchState s;
  s.target = 1;
  EXPECT_EQ(m.VisibleOctants(s, 0), 0xFFu);  // nothing in front of `near`: all eight octants
  EXPECT_EQ(m.VisibleOctants(s, 1), 0u);     // `far` is wholly behind it
  s.removed = 1u << 0;
  EXPECT_EQ(m.VisibleOctants(s, 0), 0u);  // removed objects are not seen
  EXPECT_EQ(m.VisibleOctants(s, 1), 0xFFu);
  // From the back pose the roles swap: `far` hides part of nothing, `near` is behind `far`
  // only where `far` covers it (it is smaller), so `near` keeps some octants.
  s.removed = 0;
  s.base = 3;
  EXPECT_EQ(m.VisibleOctants(s, 1), 0xFFu);
  const std::uint32_t near_from_back = m.VisibleOctants(s, 0);
  EXPECT_NE(near_from_back, 0u);
}

TEST_F(ObjectSearchModelTest, TheGuessOccludesOnlyWhenItIsTheTarget) {
  const ObjectSearchModel m = Make({far_});
  SearchState s;
  s.set_guess_center(OnTable(1.1, 0.0, 0.08, 0.08, 0.12).center);
  s.target = kGuess;  // the target is the guessed object, standing just in front of `far`
  EXPECT_NE(m.VisibleOctants(s, kGuess), 0u);
  EXPECT_NE(m.VisibleOctants(s, 0), 0xFFu);  // part of `far` is hidden behind the guess
  s.target = 0;  // the target is `far`: no guessed object stands anywhere
  EXPECT_EQ(m.VisibleOctants(s, kGuess), 0u);
  EXPECT_EQ(m.VisibleOctants(s, 0), 0xFFu);
}

TEST_F(ObjectSearchModelTest, WithSelfOcclusionAViewShowsTheFacesTurnedToTheCamera) {
  ModelOptions options;
  const ObjectSearchModel plain = Make({near_}, options);
  options.self_occlusion = true;
  const ObjectSearchModel occluding = Make({near_}, options);
  SearchState s;  // the front pose: the camera is on the box's - x side
  EXPECT_EQ(plain.VisibleOctants(s, 0), 0xFFu);
  const std::uint32_t front = occluding.VisibleOctants(s, 0);
  EXPECT_EQ(front & 0x55u, 0x55u) << std::hex << front;  // the - x octants 0, 2, 4, 6
  EXPECT_EQ(front & 0x0Au, 0x00u);  // not the + x octants of the bottom, 1 and 3
  s.base = 3;                       // the back pose, on the + x side: the other bottom octants
  const std::uint32_t back = occluding.VisibleOctants(s, 0);
  EXPECT_EQ(back & 0x0Fu, 0x0Au) << std::hex << back;
  // Two views from opposite sides show every octant between them.
  EXPECT_EQ(front | back, 0xFFu);
}

TEST_F(ObjectSearchModelTest, FurnitureHidesWhatIsUnderTheTableTop) {
  KnownObject under{Box{}, 0.5};
  under.box.center = {1.0, 0.0, 0.2};
  under.box.extents = {0.1, 0.1, 0.1};
  const ObjectSearchModel m = Make({under});
  SearchState s;
  EXPECT_EQ(m.VisibleOctants(s, 0), 0u);
}

TEST_F(ObjectSearchModelTest, DeclareAndRemoveFollowTheOctantThresholds) {
  ModelOptions o;  // n_odds 2, C_t 2, C_d -2
  const ObjectSearchModel m = Make({near_, far_}, o);
  SearchState s;
  s.log_odds[0].fill(2.5f);
  EXPECT_TRUE(m.Declarable(s, 0));
  s.log_odds[0][3] = 0.0f;  // one octant never seen: two smallest average 1.25 < 2
  EXPECT_FALSE(m.Declarable(s, 0));
  s.log_odds[0][3] = 1.5f;  // (1.5 + 2.5) / 2 = 2
  EXPECT_TRUE(m.Declarable(s, 0));
  s.removed = 1u;
  EXPECT_FALSE(m.Declarable(s, 0));

  s = SearchState{};
  s.log_odds[1].fill(-3.0f);
  EXPECT_TRUE(m.Removable(s, 1));
  s.log_odds[1][0] = 0.0f;  // two largest: (0 - 3) / 2 = -1.5 > -2
  EXPECT_FALSE(m.Removable(s, 1));
  ActionList legal;
  m.RootLegalActions(s, legal);
  EXPECT_FALSE(legal.contains(m.Remove(1)));
  EXPECT_FALSE(legal.contains(m.MoveBase(0)));  // already there
  EXPECT_TRUE(legal.contains(m.MoveBase(2)));

  const ObjectSearchModel heavy = Make({KnownObject{near_.box, 0.0}});
  SearchState t;
  t.log_odds[0].fill(-5.0f);
  EXPECT_FALSE(heavy.Removable(t, 0));  // r_move = 0 is never worth trying

  // n_odds = 1 is the hardest test: every octant must pass.
  ModelOptions strict = o;
  strict.n_odds = 1;
  const ObjectSearchModel m1 = Make({near_}, strict);
  SearchState u;
  u.log_odds[0].fill(2.5f);
  u.log_odds[0][6] = 1.9f;
  EXPECT_FALSE(m1.Declarable(u, 0));
  EXPECT_TRUE(m.Declarable(u, 0));
}

TEST_F(ObjectSearchModelTest, APartlyHiddenViewTellsNothingWithAMinimumOfOctants) {
  // From the front pose `near` hides the half of the target nearer the middle; `near` itself
  // shows all eight octants.
  const KnownObject aside{OnTable(1.2, 0.25, 0.08, 0.3, 0.12), 0.9};
  ModelOptions o;
  o.detection_min_octants = 8;
  const ObjectSearchModel strict = Make({near_, aside}, o);
  const ObjectSearchModel every = Make({near_, aside});
  SearchState start;
  start.target = 1;
  const std::uint32_t partial = strict.VisibleOctants(start, 1);
  ASSERT_NE(partial, 0u);
  ASSERT_NE(partial, 0xFFu);
  ASSERT_EQ(strict.VisibleOctants(start, 0), 0xFFu);
  EXPECT_FALSE(strict.DetectorSees(partial));
  EXPECT_TRUE(strict.DetectorSees(0xFFu));
  EXPECT_TRUE(every.DetectorSees(partial));
  Rng rng(3);
  int moved_every = 0, near_moved = 0;
  for (int i = 0; i < 200; ++i) {
    SearchState s = start;
    const SearchObservation seen = strict.Observe(s, rng);
    EXPECT_EQ(seen.Mask(1), partial);  // the view still shows where it is
    EXPECT_FALSE(seen.Detected(1));
    EXPECT_EQ(s.log_odds[1], start.log_odds[1]);  // ... but neither a hit nor a miss
    if (s.log_odds[0] != start.log_odds[0]) ++near_moved;
    SearchState t = start;
    every.Observe(t, rng);
    if (t.log_odds[1] != start.log_odds[1]) ++moved_every;
  }
  EXPECT_EQ(near_moved, 200);   // a full view of `near` is a miss or a (false) hit
  EXPECT_EQ(moved_every, 200);  // the paper's model counts the partial view too
  o.detection_min_octants = 9;
  EXPECT_FALSE(o.Validate().ok());
}

TEST_F(ObjectSearchModelTest, AMissOnAnObjectThatLooksSmallTellsLittle) {
  // A 3.5 cm eraser and an 8 cm cup side by side at the table's back, both in full view.
  const KnownObject eraser{OnTable(1.2, -0.15, 0.035, 0.05, 0.02), 0.9};
  const KnownObject cup{OnTable(1.2, 0.15, 0.08, 0.08, 0.12), 0.9};
  const ModelOptions paper;
  ModelOptions sized;
  sized.detection_full_pixels = 1000.0;
  const ObjectSearchModel plain = Make({eraser, cup}, paper);
  const ObjectSearchModel scaled = Make({eraser, cup}, sized);
  SearchState s;
  ASSERT_EQ(scaled.VisibleOctants(s, 0), 0xFFu);
  ASSERT_EQ(scaled.VisibleOctants(s, 1), 0xFFu);
  const double f_eraser = scaled.DetectionScale(s, 0);
  const double f_cup = scaled.DetectionScale(s, 1);
  EXPECT_EQ(plain.DetectionScale(s, 0), 1.0);  // the paper's model: every view alike
  EXPECT_LT(f_eraser, 0.5);
  EXPECT_GT(f_cup, 2.0 * f_eraser);
  // A hit is as telling at any size; a miss on the eraser far less than on the cup.
  EXPECT_EQ(scaled.DetectionLogLikelihoodRatio(true, f_eraser),
            plain.DetectionLogLikelihoodRatio(true, 1.0));
  const double miss_eraser = scaled.DetectionLogLikelihoodRatio(false, f_eraser);
  EXPECT_LT(miss_eraser, 0.0);
  EXPECT_GT(miss_eraser, 0.3 * scaled.DetectionLogLikelihoodRatio(false, 1.0));
  // The octants' log-odds after a miss move by l_miss times the same share.
  SearchObservation missed;
  missed.Set(0, 0xFFu, false);
  missed.Set(1, 0xFFu, false);
  SearchState t = s;
  scaled.ApplyObservation(t, missed);
  SearchState u = s;
  plain.ApplyObservation(u, missed);
  EXPECT_FLOAT_EQ(u.log_odds[0][0], -1.0f);
  EXPECT_GT(t.log_odds[0][0], -0.3f);
  EXPECT_LT(t.log_odds[0][0], 0.0f);
  EXPECT_LT(t.log_odds[1][0], t.log_odds[0][0]);
  // The drawn detections follow f * p_tp: the eraser as the target fires far less often.
  Rng rng(11);
  int eraser_hits = 0, cup_hits = 0;
  constexpr int kDraws = 4000;
  for (int i = 0; i < kDraws; ++i) {
    SearchState a = s;
    a.target = 0;
    eraser_hits += scaled.Observe(a, rng).Detected(0) ? 1 : 0;
    SearchState b = s;
    b.target = 1;
    cup_hits += scaled.Observe(b, rng).Detected(1) ? 1 : 0;
  }
  const double p_tp = sized.detection_true_positive;
  EXPECT_NEAR(eraser_hits / static_cast<double>(kDraws), f_eraser * p_tp, 0.03);
  EXPECT_NEAR(cup_hits / static_cast<double>(kDraws), f_cup * p_tp, 0.03);
  // The guess looks as large as the target's expected size from where it stands.
  SearchState g;
  g.set_guess_center(OnTable(1.2, 0.15, 0.08, 0.08, 0.12).center);
  sized.target_size = {0.08, 0.08, 0.12};
  EXPECT_NEAR(Make({}, sized).DetectionScale(g, kGuess), f_cup, 1e-6);
  sized.detection_full_pixels = -1.0;
  EXPECT_FALSE(sized.Validate().ok());
}

TEST_F(ObjectSearchModelTest, TheGuessIsDeclarableInsideTheTreeOnly) {
  const ObjectSearchModel m = Make({near_});
  SearchState s;
  s.log_odds[kGuess].fill(3.0f);
  ActionList tree, root;
  m.LegalActions(s, tree);
  m.RootLegalActions(s, root);
  EXPECT_TRUE(tree.contains(m.DeclareGuess()));
  EXPECT_FALSE(root.contains(m.DeclareGuess()));
}

TEST_F(ObjectSearchModelTest, RewardsOfDeclaringAndRemoving) {
  const ObjectSearchModel m = Make({near_, far_});
  Rng rng(1);
  SearchState s;
  s.target = 1;
  SearchState t = s;
  auto out = m.Step(t, m.Declare(1), rng);
  EXPECT_TRUE(out.terminal);
  EXPECT_EQ(out.reward, 10000.0);
  t = s;
  EXPECT_EQ(m.Step(t, m.Declare(0), rng).reward, -10000.0);
  t = s;
  out = m.Step(t, m.Remove(0), rng);  // not movable in this particle
  EXPECT_EQ(out.reward, -20.0 - 100.0);
  EXPECT_EQ(t.removed, 0u);
  t = s;
  t.movable = 1u;
  out = m.Step(t, m.Remove(0), rng);
  EXPECT_EQ(out.reward, -20.0);
  EXPECT_EQ(t.removed, 1u);
  // With `near` gone, `far` (the target) is seen and its octants move.
  EXPECT_EQ(out.observation.Mask(1), 0xFFu);
  const float expected = out.observation.Detected(1) ? 1.0f : -1.0f;
  EXPECT_EQ(t.log_odds[1][0], expected);
}

TEST(SearchObservationTest, EveryObjectsBitsRoundTrip) {
  Rng rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    SearchObservation o;
    std::array<std::uint32_t, kMaxObjects + 1> masks{};
    std::array<bool, kMaxObjects + 1> det{};
    for (int j = 0; j <= kMaxObjects; ++j) {
      masks[static_cast<std::size_t>(j)] = rng.UniformInt(256);
      det[static_cast<std::size_t>(j)] = rng.Bernoulli(0.5);
      o.Set(j, masks[static_cast<std::size_t>(j)], det[static_cast<std::size_t>(j)]);
    }
    for (int j = 0; j <= kMaxObjects; ++j) {
      ASSERT_EQ(o.Mask(j), masks[static_cast<std::size_t>(j)]) << j;
      ASSERT_EQ(o.Detected(j), det[static_cast<std::size_t>(j)]) << j;
    }
    SearchObservation copy = o;
    EXPECT_EQ(copy, o);
    EXPECT_EQ(absl::Hash<SearchObservation>{}(copy), absl::Hash<SearchObservation>{}(o));
    copy.Set(3, 0, true);  // one more bit
    if (!det[3]) {
      EXPECT_NE(copy, o);
    }
  }
}

TEST_F(ObjectSearchModelTest, PomcpPlansOnTheModel) {
  // The model satisfies the engine's contract and a search runs on it.
  const ObjectSearchModel m = Make({near_, far_});
  PomcpOptions o;
  o.particles = 100;
  Pomcp<ObjectSearchModel> planner(m, o, 3);
  std::vector<SearchState> particles(100);
  Rng rng(2);
  for (SearchState& s : particles) {
    s.target = static_cast<std::int8_t>(rng.Bernoulli(0.5) ? 1 : kGuess);
    s.movable = rng.Bernoulli(0.9) ? 1u : 0u;
    s.set_guess_center(OnTable(1.2, 0.3, 0.08, 0.08, 0.12).center);
  }
  planner.Reset(particles);
  const PlanResult r = planner.Plan(StopCondition::Simulations(2000));
  EXPECT_NE(r.action, kNoAction);
  int index = 0;
  EXPECT_NE(m.Decode(r.action, &index), ObjectSearchModel::Kind::kDeclareGuess);
}

}  // namespace
}  // namespace ferret::planner::object_search

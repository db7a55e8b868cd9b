// Theorem 1 of the GPOMCP appendix on a small instance, with exact values.
//
// The reuse approximation builds the belief after a step from histories recorded before a new
// object was known: what they saw of the old objects (and the guess) stays, the new object is
// added as the old ones let it be seen. Theorem 1 bounds the resulting value error by
// gamma * R_max * delta / (1 - gamma), delta the L1 distance between the reused and the exact
// belief. Here both values are computed exactly: detections are deterministic (p_tp = 1,
// p_fp = 0), so the particle belief's children are a partition of its particles and the
// finite-horizon optimal value is an expectimax over them. The test compares, for each first
// action, the exact child beliefs (the grown model's steps) with the reused ones
// (ExtendRecordedStep on the old model's steps), and bounds their value gap with the delta
// the solver estimates: twice the share of steps ExtendRecordedStep marks approximate (a
// particle whose observation changed moves its 1/N of mass from one child to another).
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "absl/container/flat_hash_map.h"
#include "planner/object_search/history_extension.h"
#include "planner/object_search/object_search_model.h"
#include "tests/world/test_workspace.h"

namespace ferret::planner::object_search {
namespace {

using Belief = std::vector<SearchState>;
using Children = absl::flat_hash_map<SearchObservation, Belief>;

bool SameState(const SearchState& a, const SearchState& b) {
  return a.base == b.base && a.head == b.head && a.lift == b.lift && a.target == b.target &&
         a.movable == b.movable && a.removed == b.removed && a.guess_center == b.guess_center &&
         a.log_odds == b.log_odds;
}

// The optimal value of a particle belief over `horizon` steps, by expectimax: each action's
// particles are stepped and grouped by what they observe.
class ExactValue {
 public:
  explicit ExactValue(const ObjectSearchModel& model) : model_(model) {}

  // The value of a step from `n` particles, given its immediate reward sum and its children,
  // with `horizon` steps counted from that step.
  double Continue(double reward_sum, const Children& children, std::size_t n, int horizon) const {
    double q = reward_sum / static_cast<double>(n);
    for (const auto& [o, child] : children) {
      q += model_.Discount() * static_cast<double>(child.size()) / static_cast<double>(n) *
           Value(child, horizon - 1);
    }
    return q;
  }

  double Q(const Belief& b, Action a, int horizon) const {
    Children children;
    double reward_sum = 0.0;
    Rng rng(1);  // no draw decides anything with deterministic detections
    for (SearchState s : b) {
      const auto out = model_.Step(s, a, rng);
      reward_sum += out.reward;
      if (!out.terminal) children[out.observation].push_back(s);
    }
    return Continue(reward_sum, children, b.size(), horizon);
  }

  // Below the root: the legal actions (including declaring the guess) are the same for every
  // particle of a node, since they depend on the history only.
  double Value(const Belief& b, int horizon) const {
    if (horizon == 0 || b.empty()) return 0.0;
    ActionList actions;
    model_.LegalActions(b.front(), actions);
    double best = -std::numeric_limits<double>::infinity();
    for (Action a : actions) best = std::max(best, Q(b, a, horizon));
    return actions.empty() ? 0.0 : best;
  }

 private:
  const ObjectSearchModel& model_;
};

class ReuseBoundTest : public testing::Test {
 protected:
  static ModelOptions Deterministic() {
    ModelOptions o;
    o.detection_true_positive = 1.0;
    o.detection_false_positive = 0.0;
    o.log_odds_hit = 2.0;  // one clear sighting of the target makes it declarable
    return o;
  }

  // The belief at the root: the old object `a_` is the target in some particles, the guessed
  // object in the others, its centre on a grid over the table top; move-abilities vary.
  Belief Particles() const {
    Belief b;
    std::uint32_t bits = 0;
    for (int k = 0; k < 8; ++k) {
      SearchState s;
      s.target = 0;
      s.movable = bits++ & 3u;
      b.push_back(s);
    }
    for (double x = 0.75; x < 1.4; x += 0.2) {
      for (double y = -0.5; y < 0.55; y += 0.125) {
        SearchState s;
        s.target = kGuess;
        s.movable = bits++ & 3u;
        s.set_guess_center({x, y, 0.76});
        b.push_back(s);
      }
    }
    return b;
  }

  Workspace workspace_ = TableWorkspace();
  // Old: a box at the back right of the table. New: a tall box at the front left, which from
  // the front poses hides part of the table behind it.
  KnownObject a_{OnTable(1.2, 0.35, 0.1, 0.1, 0.15), 0.9};
  KnownObject n_{OnTable(0.8, -0.15, 0.12, 0.12, 0.35), 0.9};
};

TEST_F(ReuseBoundTest, ValueGapOfTheReusedBeliefStaysInsideTheBound) {
  const ModelOptions options = Deterministic();
  auto old_model = ObjectSearchModel::Create(workspace_, {a_}, options);
  auto grown = ObjectSearchModel::Create(workspace_, {a_, n_}, options);
  ASSERT_TRUE(old_model.ok() && grown.ok());
  constexpr int kFirstNew = 1;
  constexpr int kHorizon = 3;
  const double gamma = options.discount;
  const double r_max = std::max({options.reward_declare, std::abs(options.reward_step),
                                 std::abs(options.reward_step + options.reward_failed_remove)});
  const Belief root = Particles();
  const auto n = root.size();
  const ExactValue exact(*grown);

  ActionList actions;
  grown->RootLegalActions(root.front(), actions);
  ASSERT_FALSE(actions.empty());
  double v_exact = -std::numeric_limits<double>::infinity();
  double v_reused = v_exact;
  double max_delta = 0.0;
  int exercised = 0;  // actions whose reuse is approximate for some particles but not all
  for (Action a : actions) {
    int index = 0;
    const auto kind = grown->Decode(a, &index);
    const bool recorded_before =
        (kind != ObjectSearchModel::Kind::kRemove && kind != ObjectSearchModel::Kind::kDeclare) ||
        index < kFirstNew;
    const double q_exact = exact.Q(root, a, kHorizon);
    v_exact = std::max(v_exact, q_exact);
    if (!recorded_before) {  // no old history holds it: fresh simulations, exact
      v_reused = std::max(v_reused, q_exact);
      continue;
    }
    Children reused;
    double reward_sum = 0.0;
    std::size_t approximate = 0;
    Rng rng(1);
    for (const SearchState& start : root) {
      SearchState recorded = start;  // the old model ignores the new object's fields
      const auto step = old_model->Step(recorded, a, rng);
      reward_sum += step.reward;
      if (step.terminal) continue;
      SearchState extended = start;
      SearchObservation o = step.observation;
      const bool approx = ExtendRecordedStep(*grown, kFirstNew, a, extended, o, rng);
      SearchState full = start;
      const auto truth = grown->Step(full, a, rng);
      if (approx) {
        ++approximate;
      } else {
        // A step not marked approximate must be the grown model's step itself.
        EXPECT_TRUE(o == truth.observation && SameState(extended, full))
            << "action " << a << ": an unmarked reused step differs from the grown model's";
      }
      reused[o].push_back(extended);
    }
    const double q_reused = exact.Continue(reward_sum, reused, n, kHorizon);
    v_reused = std::max(v_reused, q_reused);
    const double delta = 2.0 * static_cast<double>(approximate) / static_cast<double>(n);
    max_delta = std::max(max_delta, delta);
    const double gap = std::abs(q_exact - q_reused);
    const double bound = gamma * r_max * delta / (1.0 - gamma);
    EXPECT_LE(gap, bound + 1e-9) << "action " << a << ": " << approximate << " of " << n
                                 << " steps approximate";
    if (approximate > 0 && approximate < n / 2 && gap > 1e-6) ++exercised;
  }
  // The instance must exercise the approximation: otherwise the bounds above hold trivially.
  EXPECT_GT(exercised, 0);
  EXPECT_GT(std::abs(v_exact - v_reused), 0.0);
  EXPECT_LE(std::abs(v_exact - v_reused), gamma * r_max * max_delta / (1.0 - gamma) + 1e-9);
}

}  // namespace
}  // namespace ferret::planner::object_search

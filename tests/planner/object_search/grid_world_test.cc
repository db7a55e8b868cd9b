#include "planner/object_search/grid_world.h"

#include <gtest/gtest.h>

#include "planner/object_search/object_search_model.h"
#include "planner/object_search/search_session.h"
#include "tests/world/test_workspace.h"

namespace ferret::planner::object_search {
namespace {

double MassInside(const GridWorld& g, const Box& box) {
  return g.MassUnder(g.Probabilities(), box);
}

TEST(GridWorldTest, OptionsValidate) {
  EXPECT_TRUE(GridWorldOptions{}.Validate().ok());
  GridWorldOptions o;
  o.resolution = 0.0;
  EXPECT_EQ(o.Validate().message(), "GridWorldOptions::resolution = 0, must be in (0, 1] m");
}

// An 8000 x 8000 grid once took 2.4 GB before the first step; 50000^2 overflowed an int.
TEST(GridWorldTest, CheckSizeRefusesMoreCellsThanTheLimit) {
  Workspace w = TableWorkspace();
  GridWorldOptions o;
  EXPECT_TRUE(GridWorld::CheckSize(w, o).ok());
  for (double side : {160.0, 1000.0}) {  // 8000 and 50000 cells a side at 2 cm
    w.bounds_max.x() = w.bounds_min.x() + side;
    w.bounds_max.y() = w.bounds_min.y() + side;
    const absl::Status s = GridWorld::CheckSize(w, o);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << side;
    EXPECT_NE(std::string(s.message()).find("at most 1000000 cells"), std::string::npos) << s;
  }
  w.bounds_max.x() = w.bounds_min.x() + 20.0;  // 1000 x 1000 cells: the limit itself
  w.bounds_max.y() = w.bounds_min.y() + 20.0;
  EXPECT_TRUE(GridWorld::CheckSize(w, o).ok());
  SessionOptions session;
  w.bounds_max.y() += 0.05;
  EXPECT_EQ(SearchSession::Create(w, session, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(GridWorldTest, ShapeCoversTheFootprintAndOnlyTheTableSupports) {
  const Workspace w = TableWorkspace();
  const GridWorld g(w, {}, {0.08, 0.08, 0.12});
  EXPECT_EQ(g.cols(), 40);  // 0.8 m at 2 cm
  EXPECT_EQ(g.rows(), 60);
  int r, c;
  ASSERT_TRUE(g.CellOf(1.0, 0.0, &r, &c));
  EXPECT_TRUE(g.supported(r, c));
  const std::vector<float> p = g.Probabilities();
  double total = 0;
  for (float v : p) total += v;
  EXPECT_NEAR(total, 1.0, 1e-4);
}

// The convergence argument of appendix A on a simulated run: the robot looks at the table from
// every stand-off pose and head preset; the detector reports the target where it is visible.
// The normalised mass must gather on the target's cells.
TEST(GridWorldTest, LogOddsConvergeToTheTargetCells) {
  const Workspace w = TableWorkspace();
  const Box target = OnTable(1.15, 0.2, 0.08, 0.08, 0.12);
  const std::vector<KnownObject> objects = {{OnTable(0.85, 0.1, 0.1, 0.3, 0.3), 0.9},
                                            {target, 0.9},
                                            {OnTable(1.0, -0.3, 0.12, 0.12, 0.2), 0.9}};
  auto model = ObjectSearchModel::Create(w, objects, {});
  ASSERT_TRUE(model.ok()) << model.status();
  GridWorld grid(w, {}, {0.08, 0.08, 0.12});
  const double initial = MassInside(grid, target);
  SearchState s;
  s.target = 1;
  for (int round = 0; round < 3; ++round) {
    for (int b = 0; b < 4; ++b) {
      for (int h = 0; h < 3; ++h) {
        s.base = static_cast<std::int8_t>(b);
        s.head = static_cast<std::int8_t>(h);
        std::vector<GridObject> seen;
        for (int i = 0; i < 3; ++i) {
          const bool visible = model->VisibleOctants(s, i) != 0;
          seen.push_back({objects[static_cast<std::size_t>(i)].box, visible && i == 1, visible});
        }
        grid.Update(w.CameraAt(s.config()), seen);
      }
    }
  }
  const double final_mass = MassInside(grid, target);
  EXPECT_GT(final_mass, 0.5) << "initial " << initial;
  EXPECT_GT(final_mass, 20 * initial);
  // Sampling follows: most guesses land on the target.
  Rng rng(3);
  int on_target = 0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d c = grid.SampleGuessCenter(rng);
    on_target += target.FootprintContains(c.x(), c.y()) ? 1 : 0;
    EXPECT_NEAR(c.z(), 0.7 + 0.06, 1e-6);  // support heights are stored as float
  }
  EXPECT_GT(on_target, 450);
}

TEST(GridWorldTest, CellsOutOfViewAreUnchanged) {
  const Workspace w = TableWorkspace();
  GridWorld grid(w, {}, {0.08, 0.08, 0.12});
  // Looking from the front with the head turned right (-pan): the left part (+y) is not seen.
  const Camera cam = w.CameraAt({0, 2, 0});
  grid.Update(cam, {});
  int changed_left = 0, changed_right = 0;
  for (int r = 0; r < grid.rows(); ++r) {
    for (int c = 0; c < grid.cols(); ++c) {
      if (grid.log_odds(r, c) == 0.0f) continue;
      (grid.CellCenter(r, c).y() > 0.4 ? changed_left : changed_right)++;
    }
  }
  EXPECT_EQ(changed_left, 0);
  EXPECT_GT(changed_right, 100);
}

TEST(GridWorldTest, SnapshotRestoresTheSameDistribution) {
  const Workspace w = TableWorkspace();
  GridWorld a(w, {}, {0.08, 0.08, 0.12});
  a.Update(w.CameraAt({0, 0, 0}), {});
  GridWorld b(w, {}, {0.08, 0.08, 0.12});
  ASSERT_TRUE(b.SetRawLogOdds(a.raw_log_odds()).ok());
  EXPECT_EQ(a.Probabilities(), b.Probabilities());
  Rng ra(9), rb(9);
  EXPECT_EQ(a.SampleGuessCenter(ra), b.SampleGuessCenter(rb));
  EXPECT_EQ(b.SetRawLogOdds({1.0f}).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::planner::object_search

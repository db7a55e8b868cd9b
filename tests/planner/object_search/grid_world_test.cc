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

// A simulated run: `rounds` times the robot looks from every base pose, head preset and the
// first `lifts` lift levels; the detector reports objects[1], the target, where it is visible.
void LookFromEverywhere(GridWorld& grid, const Workspace& w,
                        const std::vector<KnownObject>& objects, int rounds, int lifts) {
  auto model = ObjectSearchModel::Create(w, objects, {});
  ASSERT_TRUE(model.ok()) << model.status();
  SearchState s;
  s.target = 1;
  for (int round = 0; round < rounds; ++round) {
    for (int b = 0; b < static_cast<int>(w.base_poses.size()); ++b) {
      for (int h = 0; h < static_cast<int>(w.head_presets.size()); ++h) {
        for (int l = 0; l < lifts; ++l) {
          s.base = static_cast<std::int8_t>(b);
          s.head = static_cast<std::int8_t>(h);
          s.lift = static_cast<std::int8_t>(l);
          std::vector<GridObject> seen;
          for (int i = 0; i < static_cast<int>(objects.size()); ++i) {
            const bool visible = model->VisibleOctants(s, i) != 0;
            seen.push_back({objects[static_cast<std::size_t>(i)].box, visible && i == 1, visible});
          }
          grid.Update(w.CameraAt(s.config()), seen);
        }
      }
    }
  }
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

// Boards by the hundred, or a few over a large workspace, would cost a level cell per board and
// cell, and GetBelief a map of every cell per height.
TEST(GridWorldTest, CheckSizeRefusesTooManySupportSurfaces) {
  Workspace w = TableWorkspace();
  GridWorldOptions o;
  w.furniture[0].kind = world::Furniture::Kind::kShelf;
  for (int k = 0; k < 17; ++k) w.furniture[0].shelf_levels.push_back(0.05 + 0.04 * k);
  EXPECT_EQ(GridWorld::CheckSize(w, o).message(),
            "the furniture has 17 distinct support heights, at most 16");
  w.furniture[0].shelf_levels.resize(16);
  EXPECT_TRUE(GridWorld::CheckSize(w, o).ok());
  // A 20 x 20 m workspace (1,000,000 cells) holds four support heights, not five.
  w = TableWorkspace();
  w.bounds_max.x() = w.bounds_min.x() + 20.0;
  w.bounds_max.y() = w.bounds_min.y() + 20.0;
  w.furniture[0].kind = world::Furniture::Kind::kShelf;
  w.furniture[0].shelf_levels = {0.2, 0.4, 0.6, 0.8, 1.0};
  EXPECT_EQ(GridWorld::CheckSize(w, o).message(),
            "5 support heights x 1000000 grid cells = 5000000 level cells, at most 4000000: fewer "
            "support heights, smaller workspace bounds or a coarser resolution");
  w.furniture[0].shelf_levels.pop_back();
  EXPECT_TRUE(GridWorld::CheckSize(w, o).ok());
  // Furniture of the same heights counts them once, however many pieces there are.
  w.furniture.resize(64, w.furniture[0]);
  EXPECT_TRUE(GridWorld::CheckSize(w, o).ok());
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
  GridWorld grid(w, {}, {0.08, 0.08, 0.12});
  const double initial = MassInside(grid, target);
  LookFromEverywhere(grid, w, objects, 3, 1);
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
  for (std::size_t i = 0; i < grid.num_level_cells(); ++i) {
    if (grid.log_odds(i) == 0.0f) continue;
    int r = 0, c = 0;
    grid.Locate(i, &r, &c);
    (grid.CellCenter(r, c).y() > 0.4 ? changed_left : changed_right)++;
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

// The test table turned into a two-board shelf of the same footprint, boards at 0.3 and 0.7 m.
Workspace ShelfWorkspace() {
  Workspace w = TableWorkspace();
  w.furniture[0].kind = world::Furniture::Kind::kShelf;
  w.furniture[0].shelf_levels = {0.3, 0.7};
  return w;
}

Box OnLevel(double level, double x, double y, double sx, double sy, double sz) {
  Box b = OnTable(x, y, sx, sy, sz);
  b.center.z() = level + sz / 2;
  return b;
}

TEST(GridWorldTest, EachShelfLevelIsItsOwnCell) {
  const Workspace w = ShelfWorkspace();
  const GridWorld g(w, {}, {0.08, 0.08, 0.12});
  int r, c;
  ASSERT_TRUE(g.CellOf(1.0, 0.0, &r, &c));
  ASSERT_EQ(g.levels(r, c), 2);
  EXPECT_FLOAT_EQ(g.height(g.LevelCell(r, c, 0)), 0.3f);
  EXPECT_FLOAT_EQ(g.height(g.LevelCell(r, c, 1)), 0.7f);
  EXPECT_EQ(g.num_level_cells(), static_cast<std::size_t>(2 * g.rows() * g.cols()));
  // A box on the lower board holds the lower level's mass only.
  const std::vector<float> p = g.Probabilities();
  const Box low = OnLevel(0.3, 1.0, 0.0, 0.2, 0.2, 0.2);
  EXPECT_NEAR(g.MassUnder(p, low), 100.0 / (2 * 40 * 60), 1e-4);  // 10 x 10 of 2 x 40 x 60
  EXPECT_TRUE(GridWorld::StandsOn(low, 0.3));
  EXPECT_FALSE(GridWorld::StandsOn(low, 0.7));
  // The wire's map sums a cell's levels.
  const std::vector<float> cells = g.CellProbabilities(p);
  EXPECT_NEAR(cells[static_cast<std::size_t>(r * g.cols() + c)], 2.0 / (2 * 40 * 60), 1e-6);
}

// From the front with the lift up, the upper board hides most of the lower one. A 2D grid kept
// those cells' mass (the lower level was never seen free) and then drew the guess on either
// level, so half the guesses stood on the board seen empty again and again. Each level now
// answers for itself: the guess goes where the robot has not looked.
TEST(GridWorldTest, GuessIsNotDrawnOnALevelSeenFreeFromEveryView) {
  const Workspace w = ShelfWorkspace();
  GridWorld grid(w, {}, {0.08, 0.08, 0.12});
  const Camera high = w.CameraAt({0, 0, 1});  // front pose, head centre, lift high
  for (int k = 0; k < 20; ++k) grid.Update(high, {});
  int upper_free = 0, lower_unseen = 0;
  std::vector<bool> seen_free(grid.num_level_cells(), false);
  for (std::size_t i = 0; i < grid.num_level_cells(); ++i) {
    seen_free[i] = grid.log_odds(i) <= -7.99f;
    if (grid.height(i) > 0.5f) upper_free += seen_free[i] ? 1 : 0;
    if (grid.height(i) < 0.5f) lower_unseen += grid.log_odds(i) == 0.0f ? 1 : 0;
  }
  ASSERT_GT(upper_free, 500);    // most of the upper board is in view
  ASSERT_GT(lower_unseen, 500);  // and hides most of the lower one
  Rng rng(5);
  int on_seen_free = 0, on_lower = 0;
  for (int k = 0; k < 2000; ++k) {
    std::size_t i = 0;
    const Eigen::Vector3d c = grid.SampleGuessCenter(rng, &i);
    on_seen_free += seen_free[i] ? 1 : 0;
    on_lower += grid.height(i) < 0.5f ? 1 : 0;
    EXPECT_NEAR(c.z(), grid.height(i) + 0.06, 1e-6);
  }
  EXPECT_LT(on_seen_free, 5);
  // The rest follows the unseen level cells' count, whichever level they are on.
  int upper_unseen = 0;
  for (std::size_t i = 0; i < grid.num_level_cells(); ++i) {
    upper_unseen += grid.height(i) > 0.5f && grid.log_odds(i) == 0.0f ? 1 : 0;
  }
  EXPECT_NEAR(on_lower / 2000.0, lower_unseen / double(lower_unseen + upper_unseen), 0.04);
}

// Appendix A's convergence, per level, on a simulated run around a shelf: the target on the
// lower board, another object above it; the robot looks from every configuration.
TEST(GridWorldTest, LogOddsConvergePerLevelOnAShelf) {
  const Workspace w = ShelfWorkspace();
  const Box target = OnLevel(0.3, 1.15, 0.2, 0.08, 0.08, 0.12);
  const std::vector<KnownObject> objects = {{OnLevel(0.7, 1.0, 0.2, 0.1, 0.3, 0.25), 0.9},
                                            {target, 0.9},
                                            {OnLevel(0.3, 0.8, -0.2, 0.12, 0.12, 0.2), 0.9}};
  GridWorld grid(w, {}, {0.08, 0.08, 0.12});
  const double initial = MassInside(grid, target);
  LookFromEverywhere(grid, w, objects, 6, 2);
  // Among the level cells some view saw, the mass gathers on the target's; the cells no
  // configuration sees (under the boards' front and back edges, below the camera's view) keep
  // their prior, as they must.
  const std::vector<float> p = grid.Probabilities();
  double seen_mass = 0, upper = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (grid.log_odds(i) != 0.0f) seen_mass += p[i];
    if (grid.height(i) > 0.5f) upper += p[i];
  }
  const double on_target_mass = grid.MassUnder(p, target);
  EXPECT_GT(on_target_mass, 0.6 * seen_mass) << "initial " << initial;
  EXPECT_GT(on_target_mass, 50 * initial);
  EXPECT_LT(upper, 0.05);
  Rng rng(3);
  int on_target = 0, on_unseen = 0;
  for (int i = 0; i < 1000; ++i) {
    std::size_t k = 0;
    const Eigen::Vector3d c = grid.SampleGuessCenter(rng, &k);
    on_unseen += grid.log_odds(k) == 0.0f ? 1 : 0;
    on_target += target.FootprintContains(c.x(), c.y()) && grid.height(k) < 0.5f ? 1 : 0;
  }
  EXPECT_GT(on_target, 0.6 * (1000 - on_unseen));
}

// Snapshots written before the grid had levels: every level takes its cell's value.
TEST(GridWorldTest, CellLogOddsFillEveryLevel) {
  const Workspace w = ShelfWorkspace();
  GridWorld g(w, {}, {0.08, 0.08, 0.12});
  std::vector<float> cells(static_cast<std::size_t>(g.rows() * g.cols()), 0.0f);
  cells[5] = -2.0f;
  ASSERT_TRUE(g.SetCellLogOdds(cells).ok());
  EXPECT_EQ(g.log_odds(g.LevelCell(0, 5, 0)), -2.0f);
  EXPECT_EQ(g.log_odds(g.LevelCell(0, 5, 1)), -2.0f);
  EXPECT_EQ(g.log_odds(g.LevelCell(0, 6, 1)), 0.0f);
  EXPECT_EQ(g.SetCellLogOdds({1.0f}).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace ferret::planner::object_search

// Touching objects in one cluster (cluster_split.h), on surfaces sampled as the fused map
// holds them: 5 mm apart, with a millimetre of noise, only the faces a camera saw.
#include "perception/cluster_split.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "perception/segmentation.h"
#include "world/rng.h"

namespace ferret::perception {
namespace {

constexpr double kStep = 0.005;

struct Surfaces {
  std::vector<Eigen::Vector3d> points;
  std::vector<int> owner;  // which object a point was sampled on

  // The face of the axis-aligned box [lo, hi] that looks towards -x (the camera's side) unless
  // another box hides it (`front` false), and its top when `top`.
  void Box(int id, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool top, world::Rng* rng,
           bool front = true) {
    auto add = [&](const Eigen::Vector3d& p) {
      points.emplace_back(p + 0.001 * Eigen::Vector3d(rng->Normal(), rng->Normal(), rng->Normal()));
      owner.push_back(id);
    };
    for (double y = lo.y(); y <= hi.y(); y += kStep) {
      for (double z = lo.z(); front && z <= hi.z(); z += kStep) add({lo.x(), y, z});
      if (top) {
        for (double x = lo.x(); x <= hi.x(); x += kStep) add({x, y, hi.z()});
      }
    }
  }

  // An upright cylinder's near half and top disk.
  void Cylinder(int id, const Eigen::Vector2d& c, double r, double z0, double z1, world::Rng* rng) {
    for (double a = std::numbers::pi / 2; a <= 1.5 * std::numbers::pi; a += kStep / r) {
      for (double z = z0; z <= z1; z += kStep) {
        points.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a),
                            z + 0.001 * rng->Normal());
        owner.push_back(id);
      }
    }
    for (double x = -r; x <= r; x += kStep) {
      for (double y = -r; y <= r; y += kStep) {
        if (x * x + y * y > r * r) continue;
        points.emplace_back(c.x() + x, c.y() + y, z1 + 0.001 * rng->Normal());
        owner.push_back(id);
      }
    }
  }

  std::vector<int> All() const {
    std::vector<int> all(points.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    return all;
  }

  // Whether every part holds points of one object only (at least `purity` of its points) and
  // the parts are `objects` in number.
  ::testing::AssertionResult OnePartPerObject(const std::vector<std::vector<int>>& parts,
                                              int objects, double purity = 0.98) const {
    if (static_cast<int>(parts.size()) != objects) {
      return ::testing::AssertionFailure() << parts.size() << " parts for " << objects;
    }
    std::vector<bool> taken(static_cast<std::size_t>(objects), false);
    for (const auto& part : parts) {
      std::vector<int> count(static_cast<std::size_t>(objects), 0);
      for (int i : part) ++count[static_cast<std::size_t>(owner[static_cast<std::size_t>(i)])];
      std::size_t id = 0;
      for (std::size_t k = 1; k < count.size(); ++k) {
        if (count[k] > count[id]) id = k;
      }
      if (count[id] < purity * static_cast<double>(part.size()) || taken[id]) {
        return ::testing::AssertionFailure() << "a part of " << part.size() << " points holds "
                                             << count[id] << " of object " << id;
      }
      taken[id] = true;
    }
    return ::testing::AssertionSuccess();
  }
};

TEST(ClusterSplitTest, ThreeTouchingBoxesInAUAreThreeObjects) {
  // A box in front and two boxes behind it at its ends, all touching and of one height: no
  // gap separates them, only the shape of the footprint does.
  world::Rng rng(1);
  Surfaces s;
  s.Box(0, {1.23, -0.09, 0.7}, {1.28, 0.09, 1.0}, true, &rng);
  s.Box(1, {1.28, -0.09, 0.7}, {1.40, -0.06, 1.0}, true, &rng, false);
  s.Box(2, {1.28, 0.06, 0.7}, {1.40, 0.09, 1.0}, true, &rng, false);
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 3));
}

TEST(ClusterSplitTest, AUWhoseWallsTheMapThickenedIsStillThreeObjects) {
  // The U above as a fused map may hold it, each wall 2.5 cm thicker than it is: the
  // footprint fills 70 % of its rectangle, but its inside is still a notch a cup fits in.
  world::Rng rng(7);
  Surfaces s;
  s.Box(0, {1.22, -0.10, 0.7}, {1.28, 0.10, 1.0}, true, &rng);
  s.Box(1, {1.28, -0.10, 0.7}, {1.40, -0.045, 1.0}, true, &rng, false);
  s.Box(2, {1.28, 0.045, 0.7}, {1.40, 0.10, 1.0}, true, &rng, false);
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 3));
  SplitOptions by_fill_alone;
  by_fill_alone.min_cover = 1;
  EXPECT_EQ(SplitTouching(s.points, s.All(), by_fill_alone).size(), 1u);
}

TEST(ClusterSplitTest, ACanAsTallAsTheBoxesBesideItIsNotCutIntoSquares) {
  // Nothing tells the can from the boxes 5 mm beside it (no gap, no step in height): the
  // largest rectangles would run across all three, so the cluster stays as it was.
  world::Rng rng(5);
  Surfaces s;
  s.Box(0, {1.28, -0.07, 0.7}, {1.40, -0.04, 1.0}, true, &rng);
  s.Box(1, {1.28, 0.04, 0.7}, {1.40, 0.07, 1.0}, true, &rng);
  s.Cylinder(2, {1.34, 0.0}, 0.035, 0.70, 1.0, &rng);
  EXPECT_EQ(SplitTouching(s.points, s.All(), {}).size(), 1u);
}

TEST(ClusterSplitTest, ACupInANookOfBoxesIsAnObjectOfItsOwn) {
  // Two boxes 5 mm from the cup on either side, nearer than segmentation's tolerance.
  world::Rng rng(2);
  Surfaces s;
  s.Box(0, {1.28, -0.075, 0.7}, {1.40, -0.045, 1.0}, true, &rng);
  s.Box(1, {1.28, 0.045, 0.7}, {1.40, 0.075, 1.0}, true, &rng);
  s.Cylinder(2, {1.34, 0.0}, 0.035, 0.70, 0.82, &rng);
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 3));
}

TEST(ClusterSplitTest, ACupTouchingTallerBoxesComesApartByItsHeight) {
  // The boxes 5 mm from the cup, with the gap cue off (noise fills such gaps in a fused map):
  // only the tops differ.
  world::Rng rng(5);
  Surfaces s;
  s.Box(0, {1.28, -0.07, 0.7}, {1.40, -0.04, 1.0}, true, &rng);
  s.Box(1, {1.28, 0.04, 0.7}, {1.40, 0.07, 1.0}, true, &rng);
  s.Cylinder(2, {1.34, 0.0}, 0.035, 0.70, 0.82, &rng);
  SplitOptions no_gaps;
  no_gaps.tolerance = 0;
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), no_gaps), 3, 0.9));
  no_gaps.height_step = 0;
  EXPECT_EQ(SplitTouching(s.points, s.All(), no_gaps).size(), 1u);
}

TEST(ClusterSplitTest, ACupAgainstOneWallComesApartThoughTheClusterIsNarrow) {
  // The nook with its front and one wall taken away: a 6 cm cup 5 mm from a 2 cm wall, a
  // cluster under 9 cm across. Only the height cue applies to so narrow a cluster, and it
  // parts them.
  world::Rng rng(6);
  Surfaces s;
  s.Box(0, {1.28, 0.035, 0.7}, {1.40, 0.055, 1.0}, true, &rng);
  s.Cylinder(1, {1.34, 0.0}, 0.03, 0.70, 0.80, &rng);
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 2, 0.9));
  SplitOptions no_height;
  no_height.height_step = 0;
  EXPECT_EQ(SplitTouching(s.points, s.All(), no_height).size(), 1u);
}

TEST(ClusterSplitTest, AWallsSideSeenAboveACupStaysWithTheWall) {
  // A wall 5 mm beside a cup, seen from the front and low: of the wall only its front face, the
  // front edge of its top and strips of its side above the cup's rim show, the strips' tops broken
  // where the sampling thins out. The strips are fragments; they reach higher than the cup ever
  // does, so they go to the wall, not to the cup whose rim they touch.
  world::Rng rng(8);
  Surfaces s;
  auto add = [&](int id, double x, double y, double z) {
    s.points.emplace_back(x + 0.001 * rng.Normal(), y + 0.001 * rng.Normal(),
                          z + 0.001 * rng.Normal());
    s.owner.push_back(id);
  };
  for (double y = 0.035; y <= 0.055; y += kStep) {
    for (double z = 0.7; z <= 1.0; z += kStep) add(0, 1.28, y, z);
    for (double x = 1.28; x <= 1.30; x += kStep) add(0, x, y, 1.0);  // the top's front edge
  }
  for (double x = 1.29; x <= 1.40; x += kStep) {
    const double top = x < 1.34 ? 0.89 + 0.8 * (x - 1.29) : 0.86 + 0.8 * (x - 1.34);
    for (double z = 0.80; z <= top; z += kStep) add(0, x, 0.037, z);
  }
  s.Cylinder(1, {1.34, 0.0}, 0.03, 0.70, 0.80, &rng);
  // The cup's outermost points share the strips' cells.
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 2, 0.95));
}

TEST(ClusterSplitTest, SingleObjectsStayWhole) {
  world::Rng rng(3);
  {
    Surfaces s;  // a wide box seen from the front and above
    s.Box(0, {1.0, -0.15, 0.7}, {1.2, 0.15, 0.9}, true, &rng);
    EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 1));
  }
  {
    Surfaces s;  // a wide bowl: its near wall and its inside, lower than the rim
    s.Cylinder(0, {1.1, 0.0}, 0.08, 0.70, 0.76, &rng);
    for (double x = -0.075; x <= 0.075; x += kStep) {
      for (double y = -0.075; y <= 0.075; y += kStep) {
        const double r2 = x * x + y * y;
        if (r2 > 0.075 * 0.075) continue;
        s.points.emplace_back(1.1 + x, y, 0.71 + 8.0 * r2);  // the inside, 1 cm above the table
        s.owner.push_back(0);
      }
    }
    EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 1));
  }
  {
    Surfaces s;  // a box seen from a corner: two faces meeting in an L, no top
    s.Box(0, {1.0, -0.15, 0.7}, {1.2, 0.15, 0.9}, false, &rng);
    for (double x = 1.0; x <= 1.2; x += kStep) {
      for (double z = 0.7; z <= 0.9; z += kStep) {
        s.points.emplace_back(x, -0.15, z);
        s.owner.push_back(0);
      }
    }
    EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 1));
  }
}

TEST(ClusterSplitTest, APotWithStripsAtItsSilhouetteStaysWhole) {
  // A 16 cm pot as the fused map held it in a rendered frame: its near half and lid, strips
  // of points below the rim just outside its silhouettes (tops 14 cm and 10 cm under the rim)
  // and its far rim 8 mm behind the lid. Each strip passes the point count; none is an
  // object.
  world::Rng rng(6);
  Surfaces s;
  const Eigen::Vector2d c(1.0, -0.45);
  const double r = 0.08;
  s.Cylinder(0, c, r, 0.70, 0.95, &rng);
  for (const double side : {1.0, -1.0}) {
    for (int line = 0; line < 3; ++line) {
      const double y = c.y() + side * (r + 0.004 + 0.003 * line);
      const double top = side > 0 ? 0.81 : 0.85;
      for (double z = 0.71; z <= top; z += kStep / 2) {
        s.points.emplace_back(c.x() - 0.01 + 0.001 * rng.Normal(), y, z);
        s.owner.push_back(0);
      }
    }
  }
  for (double a = -0.7; a <= 0.7; a += kStep / r) {
    s.points.emplace_back(c.x() + (r + 0.008) * std::cos(a), c.y() + (r + 0.008) * std::sin(a),
                          0.95);
    s.owner.push_back(0);
  }
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), {}), 1));
  SplitOptions no_width;  // the strips and the rim were objects of their own before the test
  no_width.min_part_width = 0;
  EXPECT_GT(SplitTouching(s.points, s.All(), no_width).size(), 1u);
}

TEST(ClusterSplitTest, NarrowClustersAreLeftAlone) {
  // Two thin boxes of one height side by side, 8 cm deep together: a gripper takes the
  // cluster as it is.
  world::Rng rng(4);
  Surfaces s;
  s.Box(0, {1.0, -0.10, 0.7}, {1.04, 0.10, 0.9}, true, &rng);
  s.Box(1, {1.05, -0.10, 0.7}, {1.08, 0.10, 0.9}, true, &rng);
  EXPECT_EQ(SplitTouching(s.points, s.All(), {}).size(), 1u);
  SplitOptions every;
  every.min_width = 0;
  EXPECT_TRUE(s.OnePartPerObject(SplitTouching(s.points, s.All(), every), 2));
}

TEST(ClusterSplitTest, OptionsAreValidated) {
  SplitOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.min_fill = 0;
  EXPECT_FALSE(o.Validate().ok());
  SegmentationOptions seg;
  seg.split.cell = -1;
  EXPECT_FALSE(seg.Validate().ok());
}

}  // namespace
}  // namespace ferret::perception

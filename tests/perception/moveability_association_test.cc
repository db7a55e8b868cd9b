// Move-ability from grasp candidates and reach, and track association across frames.
#include <gtest/gtest.h>

#include "perception/association.h"
#include "perception/moveability.h"

namespace ferret::perception {
namespace {

// Points on the visible faces (front and top) of `box`.
std::vector<Eigen::Vector3d> FacePoints(const world::Box& box) {
  std::vector<Eigen::Vector3d> out;
  const Eigen::Vector3d h = box.extents / 2.0;
  for (int i = 0; i <= 10; ++i) {
    for (int j = 0; j <= 10; ++j) {
      const double a = -1.0 + 0.2 * i, b = -1.0 + 0.2 * j;
      out.push_back(box.ToMap(Eigen::Vector3d(-h.x(), a * h.y(), b * h.z())));  // front
      out.push_back(box.ToMap(Eigen::Vector3d(a * h.x(), b * h.y(), h.z())));   // top
    }
  }
  return out;
}

TEST(MoveabilityTest, GraspableReachableObjectsScoreAndOthersDoNot) {
  const ReachModel reach = ReachModel::For(world::FetchLike());
  const std::vector<double> lifts = {0.0, 0.3};
  const std::vector<Pose2D> front = {{0.0, 0.0, 0.0}};
  const world::Box can{Eigen::Vector3d(0.9, 0.0, 0.76), 0.0, Eigen::Vector3d(0.066, 0.066, 0.12)};
  const MoveabilityResult near = EstimateMoveability(FacePoints(can), can, front, lifts, reach, {});
  EXPECT_GT(near.candidates, 0);
  EXPECT_GT(near.r_move, 0.9);

  // Wider than the gripper on both horizontal axes: no antipodal grasp at all.
  const world::Box big{Eigen::Vector3d(0.9, 0.0, 0.8), 0.0, Eigen::Vector3d(0.2, 0.3, 0.2)};
  const MoveabilityResult wide = EstimateMoveability(FacePoints(big), big, front, lifts, reach, {});
  EXPECT_EQ(wide.candidates, 0);
  EXPECT_EQ(wide.r_move, 0.0);

  // Graspable, but 3 m beyond every visited pose.
  world::Box far = can;
  far.center.x() = 3.5;
  EXPECT_EQ(EstimateMoveability(FacePoints(far), far, front, lifts, reach, {}).r_move, 0.0);
  // Seen from nowhere yet: nothing is reachable.
  EXPECT_EQ(EstimateMoveability(FacePoints(can), can, {}, lifts, reach, {}).r_move, 0.0);
}

TEST(MoveabilityTest, ABoxFittedALittleWiderThanTheGripperKeepsAChance) {
  // Fetch's opening leaves 9 cm for a grasp. A flour box 8 cm deep, fitted 9.4 cm deep from
  // fused views, is still worth trying, less so the wider it looks; 11 cm and more is not.
  const ReachModel reach = ReachModel::For(world::FetchLike());
  const std::vector<double> lifts = {0.0, 0.3};
  const std::vector<Pose2D> front = {{0.0, 0.0, 0.0}};
  const auto r_move = [&](double depth, const MoveabilityOptions& options) {
    const world::Box box{Eigen::Vector3d(0.9, 0.0, 0.8), 0.0, Eigen::Vector3d(depth, 0.22, 0.26)};
    return EstimateMoveability(FacePoints(box), box, front, lifts, reach, options).r_move;
  };
  const double exact = r_move(0.08, {});
  const double slightly = r_move(0.094, {});
  const double more = r_move(0.104, {});
  EXPECT_GT(exact, 0.9);
  EXPECT_GT(slightly, 0.6);
  EXPECT_LT(slightly, exact);
  EXPECT_GT(more, 0.0);
  EXPECT_LT(more, slightly);
  EXPECT_EQ(r_move(0.111, {}), 0.0);
  // Without the margin, a box a millimetre too wide is never tried.
  MoveabilityOptions strict;
  strict.width_error = 0.0;
  EXPECT_GT(r_move(0.08, strict), 0.9);
  EXPECT_EQ(r_move(0.094, strict), 0.0);

  MoveabilityOptions bad;
  bad.width_error = -0.01;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(AssociationTest, KeepsIdsWhileBoxesGrowAndStartsNewOnesForNewObjects) {
  Tracker tracker(0.05);
  world::Box a{Eigen::Vector3d(1.0, 0.0, 0.8), 0.0, Eigen::Vector3d(0.02, 0.2, 0.3)};
  world::Box b{Eigen::Vector3d(1.0, 0.4, 0.8), 0.0, Eigen::Vector3d(0.06, 0.06, 0.1)};
  const auto first = tracker.Associate({a, b});
  ASSERT_EQ(first.size(), 2u);
  EXPECT_NE(first[0], first[1]);
  // The first object seen more fully: its centre moves 6 cm back, its box holds the old one.
  world::Box a_full = a;
  a_full.center.x() = 1.06;
  a_full.extents.x() = 0.14;
  world::Box c{Eigen::Vector3d(0.7, -0.3, 0.75), 0.0, Eigen::Vector3d(0.05, 0.05, 0.1)};
  const auto second = tracker.Associate({c, a_full, b});
  EXPECT_EQ(second[1], first[0]);
  EXPECT_EQ(second[2], first[1]);
  EXPECT_NE(second[0], first[0]);
  EXPECT_NE(second[0], first[1]);
  EXPECT_EQ(tracker.tracks().size(), 3u);
  // Two boxes never take the same track.
  const auto third = tracker.Associate({b, b});
  EXPECT_NE(third[0], third[1]);
}

// Voxel keys a..b (sorted), standing for a cluster's voxels in the fused map.
std::vector<std::int64_t> Keys(std::int64_t a, std::int64_t b) {
  std::vector<std::int64_t> k;
  for (std::int64_t i = a; i < b; ++i) k.push_back(i);
  return k;
}

TEST(AssociationTest, SharedVoxelsKeepATrackWhoseBoxMovedAway) {
  // A 5 cm thin crate, seen first at its end: the second view shows the rest of it, and the
  // box fitted to it moves 8 cm across its thin side. The boxes no longer overlap, the voxels
  // seen first are still the map's.
  world::Box first{Eigen::Vector3d(1.25, -0.13, 0.85), 0.0, Eigen::Vector3d(0.22, 0.05, 0.3)};
  world::Box full = first;
  full.center.y() = -0.05;
  {
    Tracker tracker;
    const auto a = tracker.Associate(std::vector<Observed>{{first, Keys(0, 300)}});
    const auto b = tracker.Associate(std::vector<Observed>{{full, Keys(0, 900)}});
    EXPECT_EQ(a[0], b[0]);
    EXPECT_EQ(tracker.tracks().size(), 1u);
  }
  {
    Tracker tracker;  // by the boxes alone it becomes a second object
    const auto a = tracker.Associate({first});
    const auto b = tracker.Associate({full});
    EXPECT_NE(a[0], b[0]);
  }
}

TEST(AssociationTest, ANearbyClusterOfOtherVoxelsIsAnotherObject) {
  // A can's track, and in the next frame the can again plus a new object 3 cm from the can's
  // first box (nearer than the can's new box, which moved 5 cm as more of it showed).
  world::Box can{Eigen::Vector3d(1.25, -0.42, 0.76), 0.0, Eigen::Vector3d(0.07, 0.06, 0.12)};
  world::Box can_now = can;
  can_now.center += Eigen::Vector3d(0.04, 0.03, 0.0);
  world::Box other = can;
  other.center.x() -= 0.03;
  Tracker tracker;
  const auto a = tracker.Associate(std::vector<Observed>{{can, Keys(0, 100)}});
  const auto b =
      tracker.Associate(std::vector<Observed>{{other, Keys(1000, 1100)}, {can_now, Keys(0, 160)}});
  EXPECT_EQ(b[1], a[0]);
  EXPECT_NE(b[0], a[0]);
  // Two objects joined into one cluster for a frame, apart again in the next: both keep their
  // tracks, and no third is made.
  world::Box joined = can;
  joined.extents.y() = 0.2;
  const auto c = tracker.Associate(std::vector<Observed>{{joined, Keys(0, 1100)}});
  const auto d =
      tracker.Associate(std::vector<Observed>{{other, Keys(1000, 1100)}, {can_now, Keys(0, 160)}});
  EXPECT_TRUE(c[0] == a[0] || c[0] == b[0]);
  EXPECT_EQ(d[0], b[0]);
  EXPECT_EQ(d[1], a[0]);
  EXPECT_EQ(tracker.next_id(), 3u);
}

TEST(AssociationTest, AFaceOneViewCutIntoStripsIsOneTrackOnceSeenWhole) {
  // A box's front face, then the same face seen at a grazing angle as three strips (gaps
  // between the strips of pixels), then whole again: one object, one track.
  const world::Box face{Eigen::Vector3d(1.17, 0.0, 0.84), 0.0, Eigen::Vector3d(0.02, 0.18, 0.28)};
  std::vector<Observed> strips;
  for (std::int64_t i = 0; i < 3; ++i) {
    world::Box strip = face;
    strip.center.y() = -0.06 + 0.06 * static_cast<double>(i);
    strip.extents.y() = 0.05;
    strips.push_back({strip, Keys(300 * i, 300 * i + 250)});
  }
  Tracker tracker;
  const auto a = tracker.Associate(std::vector<Observed>{{face, Keys(0, 900)}});
  const auto b = tracker.Associate(strips);
  EXPECT_EQ(b[1], a[0]);  // the middle strip continues the face
  EXPECT_EQ(tracker.tracks().size(), 3u);
  EXPECT_TRUE(tracker.merged().empty());
  const auto c = tracker.Associate(std::vector<Observed>{{face, Keys(0, 900)}});
  EXPECT_EQ(c[0], a[0]);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  ASSERT_EQ(tracker.merged().size(), 2u);
  EXPECT_EQ(tracker.merged()[0].part, b[0]);
  EXPECT_EQ(tracker.merged()[1].part, b[2]);
  EXPECT_EQ(tracker.merged()[0].into, a[0]);
  // The next frame ends nothing more.
  tracker.Associate(std::vector<Observed>{{face, Keys(0, 900)}});
  EXPECT_TRUE(tracker.merged().empty());
}

TEST(AssociationTest, AnObjectJoinedToItsNeighbourForAFrameKeepsItsTrack) {
  // A cup beside a box, then one cluster of both (the cup's box lies inside the joined one),
  // then apart again: the cup was never a part of the box, its track stays.
  const world::Box box{Eigen::Vector3d(1.2, 0.0, 0.84), 0.0, Eigen::Vector3d(0.06, 0.18, 0.28)};
  const world::Box cup{Eigen::Vector3d(1.2, 0.14, 0.76), 0.0, Eigen::Vector3d(0.07, 0.07, 0.12)};
  world::Box joined = box;
  joined.center.y() = 0.04;
  joined.extents.y() = 0.27;
  Tracker tracker;
  const auto a =
      tracker.Associate(std::vector<Observed>{{box, Keys(0, 900)}, {cup, Keys(900, 1100)}});
  const auto b = tracker.Associate(std::vector<Observed>{{joined, Keys(0, 1100)}});
  EXPECT_EQ(b[0], a[0]);
  EXPECT_TRUE(tracker.merged().empty());
  EXPECT_EQ(tracker.tracks().size(), 2u);
  const auto c =
      tracker.Associate(std::vector<Observed>{{box, Keys(0, 900)}, {cup, Keys(900, 1100)}});
  EXPECT_EQ(c[0], a[0]);
  EXPECT_EQ(c[1], a[1]);
}

}  // namespace
}  // namespace ferret::perception

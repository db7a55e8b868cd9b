#include "world/geometry.h"

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/world/test_workspace.h"

namespace ferret::world {
namespace {

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  EXPECT_NEAR((a - b).norm(), 0.0, 1e-9) << a.transpose() << " vs " << b.transpose();
}

TEST(GeometryTest, OctantNumberingFollowsTheBoxAxes) {
  Box b;
  b.extents = {2.0, 2.0, 2.0};
  ExpectNear(OctantCenter(b, 0), {-0.5, -0.5, -0.5});
  ExpectNear(OctantCenter(b, 1), {0.5, -0.5, -0.5});
  ExpectNear(OctantCenter(b, 2), {-0.5, 0.5, -0.5});
  ExpectNear(OctantCenter(b, 4), {-0.5, -0.5, 0.5});
  ExpectNear(OctantCenter(b, 7), {0.5, 0.5, 0.5});
  b.yaw = std::numbers::pi / 2;  // the box's +x now points along the map's +y
  ExpectNear(OctantCenter(b, 1), {0.5, 0.5, -0.5});
}

TEST(GeometryTest, RaysHitMissAndStopShort) {
  Box b;
  b.center = {2.0, 0.0, 0.0};
  b.extents = {1.0, 1.0, 1.0};
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  double t = -1;
  EXPECT_TRUE(RayHitsBox({0, 0, 0}, x, 10.0, b, &t));
  EXPECT_NEAR(t, 1.5, 1e-12);
  EXPECT_FALSE(RayHitsBox({0, 0, 0}, x, 1.4, b));           // ends before the box
  EXPECT_FALSE(RayHitsBox({0, 0.6, 0}, x, 10.0, b));        // passes beside it
  EXPECT_FALSE(RayHitsBox({0, 0, 0}, -x, 10.0, b));         // points away
  EXPECT_TRUE(RayHitsBox({2.0, 0.0, 0.0}, x, 0.1, b, &t));  // starts inside
  EXPECT_EQ(t, 0.0);
  b.yaw = std::numbers::pi / 4;  // a diamond: corner at x = 2 - 0.707
  EXPECT_TRUE(RayHitsBox({0, 0, 0}, x, 10.0, b, &t));
  EXPECT_NEAR(t, 2.0 - std::sqrt(0.5), 1e-9);
}

TEST(GeometryTest, FootprintAndContainmentRespectYaw) {
  Box b;
  b.center = {1.0, 1.0, 0.5};
  b.extents = {1.0, 0.2, 1.0};
  EXPECT_TRUE(b.FootprintContains(1.45, 1.0));
  EXPECT_FALSE(b.FootprintContains(1.0, 1.15));
  b.yaw = std::numbers::pi / 2;
  EXPECT_FALSE(b.FootprintContains(1.45, 1.0));
  EXPECT_TRUE(b.FootprintContains(1.0, 1.45));
  EXPECT_TRUE(b.Contains({1.0, 1.45, 0.9}));
  EXPECT_FALSE(b.Contains({1.0, 1.45, 1.1}));
}

TEST(GeometryTest, TheShareOfABoxInsideAnotherFollowsTheirOverlapAndYaw) {
  const Box outer{Eigen::Vector3d(1.0, 0.0, 0.8), 0.0, Eigen::Vector3d(0.2, 0.4, 0.3)};
  Box inner{Eigen::Vector3d(1.0, 0.1, 0.8), 0.0, Eigen::Vector3d(0.02, 0.1, 0.2)};
  EXPECT_DOUBLE_EQ(ShareInside(inner, outer), 1.0);
  EXPECT_LT(ShareInside(outer, inner), 0.05);  // the other way round: a small part
  inner.center.y() = 0.2;                      // half beyond the outer box's side
  EXPECT_DOUBLE_EQ(ShareInside(inner, outer), 0.5);
  inner.center.y() = 0.3;
  EXPECT_DOUBLE_EQ(ShareInside(inner, outer), 0.0);
  // A long thin box along the outer box's y axis fits; turned a quarter it sticks out of the
  // 0.2 m side.
  Box stick{Eigen::Vector3d(1.0, 0.0, 0.8), 0.0, Eigen::Vector3d(0.02, 0.36, 0.1)};
  EXPECT_DOUBLE_EQ(ShareInside(stick, outer), 1.0);
  stick.yaw = std::numbers::pi / 2;
  EXPECT_NEAR(ShareInside(stick, outer), 0.2 / 0.36, 0.07);
}

TEST(GeometryTest, FrontCameraSeesTheTableAndNotBehindIt) {
  const Workspace w = TableWorkspace();
  ASSERT_TRUE(w.Validate().ok()) << w.Validate();
  const Camera cam = w.CameraAt({0, 0, 0});
  // The camera is above the front base pose, looking along +x and down.
  EXPECT_NEAR(cam.position().y(), 0.0, 1e-9);
  EXPECT_GT(cam.position().z(), 1.0);
  EXPECT_TRUE(cam.InFrustum({1.0, 0.0, 0.75}));    // the table centre
  EXPECT_FALSE(cam.InFrustum({-1.0, 0.0, 0.75}));  // behind the robot
  EXPECT_FALSE(cam.InFrustum({9.0, 0.0, 0.75}));   // beyond the range
  EXPECT_FALSE(cam.InFrustum({1.0, 3.0, 0.75}));   // far to the side
  // The optical axis projects on the principal point.
  const Eigen::Vector3d ahead = cam.camera_to_map() * Eigen::Vector3d(0, 0, 1.5);
  double u, v, depth;
  ASSERT_TRUE(cam.Project(ahead, &u, &v, &depth));
  EXPECT_NEAR(u, w.robot.camera.cx, 1e-6);
  EXPECT_NEAR(v, w.robot.camera.cy, 1e-6);
  EXPECT_NEAR(depth, 1.5, 1e-9);
  // Panning left (+pan) moves the view towards +y: a point on the left enters the image.
  const Camera left = w.CameraAt({0, 1, 0});
  double ul, vl, dl, uc, vc, dc;
  ASSERT_TRUE(left.Project({1.0, 0.3, 0.75}, &ul, &vl, &dl));
  ASSERT_TRUE(cam.Project({1.0, 0.3, 0.75}, &uc, &vc, &dc));
  EXPECT_GT(ul, uc);
  // Raising the lift raises the camera by the lift height.
  EXPECT_NEAR(w.CameraAt({0, 0, 1}).position().z() - cam.position().z(), 0.3, 1e-9);
}

TEST(GeometryTest, ABoxCoversFewerPixelsFartherAwayAndSeenEdgeOn) {
  const Workspace w = TableWorkspace();
  const Camera cam = w.CameraAt({0, 0, 0});
  // A 10 cm cube straight ahead, 1 m and 2 m along the optical axis.
  Box cube;
  cube.extents = {0.1, 0.1, 0.1};
  cube.center = cam.camera_to_map() * Eigen::Vector3d(0, 0, 1.0);
  const double near = cam.ProjectedPixels(cube);
  cube.center = cam.camera_to_map() * Eigen::Vector3d(0, 0, 2.0);
  const double far = cam.ProjectedPixels(cube);
  // At least one face's worth (0.01 m^2 * fx * fy at 1 m), at most the three faces a cube
  // can show together, and a quarter of it at twice the distance.
  const double face = 0.01 * w.robot.camera.fx * w.robot.camera.fy;
  EXPECT_GE(near, face);
  EXPECT_LE(near, std::sqrt(3.0) * face);
  EXPECT_NEAR(far, near / 4.0, 1e-6 * near);
  // A flat plate seen along its plane covers nothing; behind the camera, nothing either.
  Box plate;
  plate.extents = {0.1, 0.1, 1e-9};
  plate.center = cam.position() + Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_LT(cam.ProjectedPixels(plate), 1e-3);
  cube.center = cam.camera_to_map() * Eigen::Vector3d(0, 0, -1.0);
  EXPECT_EQ(cam.ProjectedPixels(cube), 0.0);
}

TEST(WorkspaceTest, ValidateNamesTheProblem) {
  Workspace w = TableWorkspace();
  w.lift_levels.clear();
  EXPECT_EQ(w.Validate().message(), "Workspace::lift_levels is empty, needs at least one");
  w = TableWorkspace();
  w.initial.base = 7;
  EXPECT_NE(w.Validate().message().find("initial"), std::string::npos);
  w = TableWorkspace();
  w.bounds_max.x() = 0.0;
  EXPECT_EQ(w.Validate().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(RobotModelByName("roomba").ok());
  EXPECT_EQ(RobotModelByName("stretch")->name, "stretch");
}

// The planner's state keeps each configuration index in 8 bits and one move per pose, preset
// and level in a 256-entry action list: a workspace beyond that must be refused, not planned.
TEST(WorkspaceTest, RefusesMoreConfigurationsThanThePlannerHolds) {
  Workspace w = TableWorkspace();
  w.base_poses.resize(300, w.base_poses.front());
  EXPECT_EQ(w.Validate().message(), "Workspace::base_poses has 300 entries, at most 64");
  w = TableWorkspace();
  w.head_presets.resize(17, w.head_presets.front());
  EXPECT_EQ(w.Validate().message(), "Workspace::head_presets has 17 entries, at most 16");
  w = TableWorkspace();
  w.lift_levels.resize(17, w.lift_levels.front());
  EXPECT_EQ(w.Validate().message(), "Workspace::lift_levels has 17 entries, at most 16");
  w = TableWorkspace();
  w.furniture.resize(65, w.furniture.front());
  EXPECT_EQ(w.Validate().message(), "Workspace::furniture has 65 entries, at most 64");
  w = TableWorkspace();
  w.base_poses.resize(64, w.base_poses.front());
  w.head_presets.resize(16, w.head_presets.front());
  w.lift_levels.resize(1);
  EXPECT_TRUE(w.Validate().ok()) << w.Validate();  // 1,024 configurations: the limit
  w.lift_levels.resize(2, w.lift_levels.front());
  EXPECT_NE(w.Validate().message().find("= 2048, at most 1024"), std::string::npos) << w.Validate();
}

TEST(WorkspaceTest, RefusesABoardThicknessThatIsNotPositive) {
  for (double t : {std::nan(""), -0.01, 0.0, std::numeric_limits<double>::infinity()}) {
    Workspace w = TableWorkspace();
    w.furniture.front().board_thickness = t;
    EXPECT_NE(w.Validate().message().find("board_thickness"), std::string::npos) << t;
  }
}

TEST(GeometryTest, AnOctantFacesAnEyeBeyondOneOfItsOuterFaces) {
  const PreparedBox box(Box{});  // unit cube at the origin
  std::uint32_t facing = 0;
  for (int o = 0; o < kOctants; ++o) {
    if (OctantFaces(box, o, {5.0, 0.0, 0.0})) facing |= 1u << o;
  }
  EXPECT_EQ(facing, 0xAAu);  // the + x half: octants 1, 3, 5, 7
  facing = 0;
  for (int o = 0; o < kOctants; ++o) {
    if (OctantFaces(box, o, {5.0, 0.0, 5.0})) facing |= 1u << o;
  }
  EXPECT_EQ(facing, 0xFAu);  // + x or + z: all but the - x, - z octants 0 and 2
  // The box's yaw turns its faces: rotated a quarter turn, its + x face looks along map + y.
  Box turned;
  turned.yaw = std::numbers::pi / 2;
  facing = 0;
  for (int o = 0; o < kOctants; ++o) {
    if (OctantFaces(PreparedBox(turned), o, {0.0, 5.0, 0.0})) facing |= 1u << o;
  }
  EXPECT_EQ(facing, 0xAAu);
  EXPECT_FALSE(OctantFaces(box, 0, {0.1, 0.1, 0.1}));  // inside: no face is seen
}

}  // namespace
}  // namespace ferret::world

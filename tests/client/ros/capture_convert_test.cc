#include "client/ros/core/capture_convert.h"

#include <cmath>
#include <cstring>

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "client/convert/scene_convert.h"
#include "client/ros/core/depth_points.h"
#include "client/ros/core/search_bridge.h"
#include "client/ros/core/sim_executive.h"
#include "client/sensor_frame_packing.h"
#include "sim/scene_yaml.h"

namespace ferret::client::ros_bridge {
namespace {

const std::string kScenes = std::string(FERRET_SOURCE_DIR) + "/scenes/";

// What a middleware adapter publishes from the simulated robot must come back as the very
// observation `ferret-sim --mode sensor` sends, byte for byte: the through-ROS run and the
// direct run then plan on the same input.
TEST(CaptureConvertTest, ARenderedFrameSurvivesTheRoundTripThroughACapture) {
  auto exec = SimExecutive::Create({kScenes + "hidden_1.yaml", 3, 2});
  ASSERT_TRUE(exec.ok()) << exec.status();
  const SensorCapture c = (*exec)->Capture();
  ASSERT_EQ(c.width, 640u);
  ASSERT_EQ(c.height, 480u);
  ASSERT_EQ(c.xyz.size(), 640u * 480u * 3);
  ASSERT_EQ(c.bgr.size(), 640u * 480u * 3);
  EXPECT_EQ((*exec)->TargetImages().size(), 2u);
  const v1::Observation o = ToObservation(c);
  EXPECT_EQ(ToObservation(ToCapture(o)).SerializeAsString(), o.SerializeAsString());
  EXPECT_EQ(o.sensor_frame().cloud().data().size(), 640u * 480u * 12);
  EXPECT_EQ(o.robot().last_action_outcome(), v1::ACTION_OUTCOME_UNSPECIFIED);
}

TEST(CaptureConvertTest, ACaptureWithoutColourSendsNoImage) {
  SensorCapture c;
  c.xyz = {0, 0, 1, 0.5f, 0, 1};
  c.camera = {2, 1, 500, 500, 0.5, 0};
  c.width = 2;
  c.height = 1;
  c.last_action_id = 9;
  c.last_outcome = ExecutionOutcome::kFailed;
  const v1::Observation o = ToObservation(c);
  EXPECT_FALSE(o.sensor_frame().has_image());
  EXPECT_EQ(o.sensor_frame().cloud().width(), 2u);
  EXPECT_EQ(o.robot().last_action_id(), 9u);
  EXPECT_EQ(o.robot().last_action_outcome(), v1::ACTION_OUTCOME_FAILED);
}

// Every kind of action reads back as the wire action it came from, so a simulated executive
// executes exactly what the server planned.
TEST(CaptureConvertTest, EveryActionKindSurvivesThePlannedStep) {
  auto scene = sim::LoadSceneFile(kScenes + "shelf_2.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  std::vector<v1::Action> actions(6);
  actions[0].mutable_move_base()->set_index(1);
  actions[0].mutable_move_base()->mutable_target()->set_x(0.4);
  actions[0].mutable_move_base()->mutable_target()->set_yaw(-2.5);
  actions[1].mutable_move_head()->set_index(0);
  actions[1].mutable_move_head()->set_pan(0.3);
  actions[1].mutable_move_head()->set_tilt(0.6);
  actions[2].mutable_move_lift()->set_index(1);
  actions[2].mutable_move_lift()->set_height(0.35);
  v1::RemoveObject* r = actions[3].mutable_remove_object();
  r->set_object_id(4);
  r->mutable_box()->mutable_center()->set_x(0.7);
  r->mutable_box()->set_yaw(1.2);
  r->mutable_box()->mutable_extents()->set_z(0.1);
  r->mutable_grasp_pose()->mutable_orientation()->set_w(1);
  r->mutable_place_pose()->mutable_position()->set_y(-1);
  v1::DeclareTarget* d = actions[4].mutable_declare_target();
  d->set_object_id(7);
  d->set_probability(0.97);
  d->mutable_box()->set_yaw(-0.4);
  actions[5].set_done(true);  // no action: the search stopped
  for (std::size_t i = 0; i < actions.size(); ++i) {
    actions[i].set_action_id(10 + i);
    v1::StepReply reply;
    *reply.mutable_action() = actions[i];
    reply.set_sequence(3);
    reply.mutable_stats()->set_planning_seconds(0.5);
    reply.mutable_stats()->set_perception_seconds(0.25);
    const PlannedStep s = ToPlannedStep(reply, scene->workspace);
    // Equivalent: a box the test leaves unset comes back as a zero box, the same values.
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equivalent(ToAction(s), actions[i]))
        << i << ": " << ToAction(s).ShortDebugString() << " vs " << actions[i].ShortDebugString();
    EXPECT_EQ(s.action_id, 10 + i);
    EXPECT_DOUBLE_EQ(s.server_seconds, 0.75);
    EXPECT_EQ(s.name, client::ActionName(actions[i], scene->workspace));
  }
  const PlannedStep base = ToPlannedStep(
      [&] {
        v1::StepReply reply;
        *reply.mutable_action() = actions[0];
        return reply;
      }(),
      scene->workspace);
  EXPECT_EQ(base.kind, ActionKind::kMoveBase);
  EXPECT_EQ(base.config_name, scene->workspace.base_poses[1].name);
}

TEST(CaptureConvertTest, TheBeliefViewKeepsTheGuessCellsAboveTheThresholdOnTheirLevel) {
  auto scene = sim::LoadSceneFile(kScenes + "hidden_1.yaml");
  ASSERT_TRUE(scene.ok()) << scene.status();
  v1::Belief belief;
  v1::GridWorld* g = belief.mutable_grid();
  g->set_rows(2);
  g->set_cols(3);
  g->set_resolution(0.1);
  g->mutable_origin()->set_x(1.0);
  g->mutable_origin()->set_y(-1.0);
  const float p[6] = {0.5f, 0.0f, 0.1f, 0.0f, 0.4f, 0.0f};
  v1::GridLevel* level = g->add_levels();
  level->set_height(0.75);
  level->set_probabilities(std::string(reinterpret_cast<const char*>(p), sizeof p));
  v1::ObjectBelief* o = belief.add_objects();
  o->set_object_id(5);
  o->set_target_probability(0.8);
  o->mutable_box()->set_yaw(0.5);
  const BeliefView v = ToBeliefView(belief, scene->workspace, 5, 0.2);
  ASSERT_EQ(v.guess.size(), 2u);  // 0.5 and 0.4; 0.1 is below the threshold
  EXPECT_DOUBLE_EQ(v.guess[0].x, 1.05);
  EXPECT_DOUBLE_EQ(v.guess[0].y, -0.95);
  EXPECT_DOUBLE_EQ(v.guess[1].x, 1.15);  // cell (1, 1)
  EXPECT_DOUBLE_EQ(v.guess[1].y, -0.85);
  EXPECT_DOUBLE_EQ(v.guess[1].z, 0.75);
  ASSERT_EQ(v.objects.size(), 1u);
  EXPECT_NEAR(2 * std::atan2(v.objects[0].box.pose.qz, v.objects[0].box.pose.qw), 0.5, 1e-12);
  EXPECT_EQ(v.declared_object_id, 5u);
  EXPECT_EQ(v.base_poses.size(), scene->workspace.base_poses.size());
}

// A depth camera's capture goes out as its depth image, not as the cloud it stands for, and
// the simulated robot's depth images carry the millimetres the direct client's depth frames
// carry: a search through ROS then plans on the same bytes.
TEST(CaptureConvertTest, ADepthCaptureIsSentAsItsDepthImage) {
  auto exec = SimExecutive::Create({kScenes + "hidden_1.yaml", 3, 2});
  ASSERT_TRUE(exec.ok()) << exec.status();
  const SensorCapture rendered = (*exec)->Capture();
  SensorCapture c = rendered;
  c.depth_mm = DepthMillimetresOf(c.xyz);
  c.xyz.clear();
  const v1::Observation o = ToObservation(c);
  EXPECT_FALSE(o.sensor_frame().has_cloud());
  const v1::DepthImage& d = o.sensor_frame().depth();
  EXPECT_EQ(d.encoding(), v1::DepthImage::ENCODING_MONO16_MM);
  EXPECT_EQ(d.width(), 640u);
  EXPECT_EQ(d.height(), 480u);
  std::vector<Eigen::Vector3f> points(std::size_t{640} * 480);
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i] = {rendered.xyz[3 * i], rendered.xyz[3 * i + 1], rendered.xyz[3 * i + 2]};
  }
  EXPECT_EQ(d.data(), PackDepthMono16(points, 640, 480).data());
  EXPECT_EQ(ToObservation(ToCapture(o)).SerializeAsString(), o.SerializeAsString());

  SensorCapture metres;
  metres.depth_m = {1.0f, 0.0f, NAN, 2.5f};
  metres.width = 2;
  metres.height = 2;
  metres.camera = {2, 2, 100, 100, 0.5, 0.5};
  const v1::Observation m = ToObservation(metres);
  EXPECT_EQ(m.sensor_frame().depth().encoding(), v1::DepthImage::ENCODING_F32_M);
  EXPECT_EQ(m.sensor_frame().depth().data().size(), 16u);
  EXPECT_EQ(ToObservation(ToCapture(m)).SerializeAsString(), m.SerializeAsString());
  EXPECT_TRUE(DepthMillimetresOf({1.0f, 2.0f}).empty());  // not whole points
}

TEST(SearchBridgeTest, OptionsNameWhatIsWrong) {
  SearchBridgeOptions o;
  EXPECT_NE(o.Validate().message().find("scene_file"), std::string::npos);
  o.scene_file = kScenes + "hidden_1.yaml";
  EXPECT_TRUE(o.Validate().ok());
  o.planner = "alphazero";
  EXPECT_NE(o.Validate().message().find("alphazero"), std::string::npos);
  o.planner = "pomcp_f";
  o.budget_seconds = -1;
  EXPECT_NE(o.Validate().message().find("budget_seconds"), std::string::npos);
  o.budget_seconds = 0;
  o.scene_file = kScenes + "no_such_scene.yaml";
  EXPECT_FALSE(SearchBridge::Create(o).ok());
}

TEST(SearchBridgeTest, AStepBeforeAStartIsAFailedPrecondition) {
  SearchBridgeOptions o;
  o.scene_file = kScenes + "hidden_1.yaml";
  o.server = "127.0.0.1:1";  // nothing listens; no call is made
  auto bridge = SearchBridge::Create(o);
  ASSERT_TRUE(bridge.ok()) << bridge.status();
  EXPECT_EQ((*bridge)->Step(SensorCapture()).status().code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE((*bridge)->Close().ok());
  EXPECT_EQ((*bridge)->session_id(), "");
}

}  // namespace
}  // namespace ferret::client::ros_bridge

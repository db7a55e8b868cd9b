// The measurement world as a robot acting on perceived boxes: which real object a remove or a
// declaration of a box takes hold of.
#include "sim/measurement_world.h"

#include <string>

#include <gtest/gtest.h>

#include "sim/scene_yaml.h"

namespace ferret::sim {
namespace {

namespace os = planner::object_search;

class MeasurementWorldTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/pockets_3.yaml");
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = *scene;
    auto world = MeasurementWorld::Create(scene_, {}, 1);
    ASSERT_TRUE(world.ok()) << world.status();
    world_ = *std::move(world);
  }
  std::uint64_t TrackOf(const std::string& name) const {
    for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
      if (scene_.objects[i].name == name) return i + 1;
    }
    return 0;
  }
  void Remove(std::uint64_t track) {
    os::ActionChoice a;
    a.kind = os::ObjectSearchModel::Kind::kRemove;
    world_->Execute(a, track);
  }

  Scene scene_;
  std::unique_ptr<MeasurementWorld> world_;
};

TEST_F(MeasurementWorldTest, ABoxTakesHoldOfTheObjectFillingMostOfIt) {
  // A box around the front board, both walls and the cup of the middle pocket (perception saw
  // them as one object): the hand closes on the front board, not on the nearest centre.
  world::Box merged{Eigen::Vector3d(1.31, 0.0, 0.85), 0.0, Eigen::Vector3d(0.18, 0.2, 0.3)};
  EXPECT_EQ(world_->TrackAt(merged), TrackOf("front_b"));
  Remove(TrackOf("front_b"));
  EXPECT_EQ(world_->last_outcome(), world::ActionOutcome::kSucceeded);
  // The same box again: front_b is gone, a wall fills most of what is left.
  const std::uint64_t next = world_->TrackAt(merged);
  EXPECT_TRUE(next == TrackOf("side_b_l") || next == TrackOf("side_b_r")) << next;
  // The cup's own box is the cup.
  EXPECT_EQ(world_->TrackAt(scene_.objects[0].box), TrackOf("cup"));
}

TEST_F(MeasurementWorldTest, ABoxOverNothingStandingTakesHoldOfNothing) {
  const world::Box front_b = scene_.objects[static_cast<std::size_t>(TrackOf("front_b") - 1)].box;
  Remove(TrackOf("front_b"));
  // Where front_b stood there is empty table now: the old box holds nothing standing (the
  // walls behind are more than 10 cm from its centre).
  world::Box stale = front_b;
  stale.center.x() -= 0.03;
  EXPECT_EQ(world_->TrackAt(stale), 0u);
  Remove(world_->TrackAt(stale));
  EXPECT_EQ(world_->last_outcome(), world::ActionOutcome::kFailed);
  // Empty space far from everything.
  world::Box air{Eigen::Vector3d(0.7, 0.5, 1.3), 0.0, Eigen::Vector3d(0.05, 0.05, 0.05)};
  EXPECT_EQ(world_->TrackAt(air), 0u);
}

}  // namespace
}  // namespace ferret::sim

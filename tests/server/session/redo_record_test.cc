#include "server/session/redo_record.h"

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

#include "server/session/observation_packing.h"

namespace ferret::server {
namespace {

TEST(RedoRecordTest, RoundTripsObservationSimulationsAndOverride) {
  RedoRecord r;
  r.simulations = 12345;
  r.observation.mutable_robot()->set_last_action_id(7);
  r.override_action.mutable_move_lift()->set_index(2);
  auto back = DecodeRedo(EncodeRedo(r));
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->simulations, 12345u);
  EXPECT_EQ(back->observation.robot().last_action_id(), 7u);
  EXPECT_EQ(back->override_action.move_lift().index(), 2u);

  RedoRecord plain;
  plain.simulations = 1;
  auto none = DecodeRedo(EncodeRedo(plain));
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->override_action.kind_case(), v1::Action::KIND_NOT_SET);
}

TEST(RedoRecordTest, ASensorStepsRecordKeepsItsFrameItsRemovalAndItsPerceptionTime) {
  RedoRecord r;
  r.simulations = 800;
  r.removed_object = 4;
  r.perception_seconds = 0.125;
  v1::PointCloud* cloud = r.observation.mutable_sensor_frame()->mutable_cloud();
  cloud->set_encoding(v1::PointCloud::ENCODING_XYZ_F32);
  cloud->set_data(std::string(std::size_t{12} * 1000, '\x3f'));
  const std::string bytes = EncodeRedo(r);
  EXPECT_LT(bytes.size(), cloud->data().size() / 4);
  // Or without the frame, which the step stored apart: the record and the frame decode to the
  // same record.
  const std::string apart = EncodeRedoWithoutObservation(r);
  EXPECT_LT(apart.size(), 100u);
  for (auto back : {DecodeRedo(bytes), DecodeRedo(apart, PackObservation(r.observation))}) {
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->simulations, 800u);
    EXPECT_EQ(back->removed_object, 4u);
    EXPECT_DOUBLE_EQ(back->perception_seconds, 0.125);
    EXPECT_EQ(back->observation.SerializeAsString(), r.observation.SerializeAsString());
  }
  // A record whose frame is missing cannot be re-executed.
  EXPECT_EQ(DecodeRedo(apart).status().code(), absl::StatusCode::kDataLoss);
}

TEST(RedoRecordTest, RecordsOfTheFirstFormStillDecode) {
  // "FRD1": u64 simulations, u64 length + observation, u64 length + action.
  v1::Observation o;
  o.mutable_robot()->set_last_action_id(5);
  const std::string observation = o.SerializeAsString();
  std::string bytes = "FRD1";
  auto put = [&bytes](std::uint64_t v) { bytes.append(reinterpret_cast<const char*>(&v), 8); };
  put(77);
  put(observation.size());
  bytes += observation;
  put(0);
  auto back = DecodeRedo(bytes);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->simulations, 77u);
  EXPECT_EQ(back->observation.robot().last_action_id(), 5u);
  EXPECT_EQ(back->removed_object, 0u);
}

TEST(RedoRecordTest, DamagedBytesAreDataLoss) {
  RedoRecord r;
  r.simulations = 3;
  r.observation.mutable_robot()->set_last_action_id(1);
  const std::string bytes = EncodeRedo(r);
  for (const std::string& bad : {std::string(), std::string("FRDX") + bytes.substr(4),
                                 bytes.substr(0, bytes.size() - 1), bytes + "x"}) {
    EXPECT_EQ(DecodeRedo(bad).status().code(), absl::StatusCode::kDataLoss);
  }
}

}  // namespace
}  // namespace ferret::server

// CreateSession's planner options as the server reads them: what a client leaves unset takes
// the default that fits how the session sees its target.
#include "server/convert/session_config_convert.h"

#include <cmath>

#include <gtest/gtest.h>

#include "client/convert/scene_convert.h"
#include "sim/scene_yaml.h"

namespace ferret::server {
namespace {

v1::SessionConfig Table() {
  auto scene = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/table_4.yaml");
  EXPECT_TRUE(scene.ok()) << scene.status();
  return client::SessionConfigFor(*scene);
}

TEST(SessionConfigConvertTest, ATargetGivenByImagesIgnoresPartlyHiddenViews) {
  v1::SessionConfig config = Table();
  auto measured = FromProto(config);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_EQ(measured->options.model.detection_min_octants, 1);  // the paper's model

  config.mutable_target()->add_images("not decoded here");
  auto imaged = FromProto(config);
  ASSERT_TRUE(imaged.ok()) << imaged.status();
  EXPECT_EQ(imaged->options.model.detection_min_octants, 6);

  config.mutable_planner_options()->set_detection_min_octants(2);  // the client's word counts
  auto chosen = FromProto(config);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_EQ(chosen->options.model.detection_min_octants, 2);

  config.mutable_planner_options()->set_detection_min_octants(9);
  auto bad = FromProto(config);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("detection_min_octants"), std::string::npos);
}

TEST(SessionConfigConvertTest, ATargetGivenByImagesDoesNotGoBackToViewsThatToldNothing) {
  v1::SessionConfig config = Table();
  auto measured = FromProto(config);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_EQ(measured->options.avoid_revisits_after, 0);  // the paper's loop

  config.mutable_target()->add_images("not decoded here");
  auto imaged = FromProto(config);
  ASSERT_TRUE(imaged.ok()) << imaged.status();
  EXPECT_EQ(imaged->options.avoid_revisits_after, 2);
  EXPECT_EQ(Complete(config, *imaged).planner_options().avoid_revisits_after(), 2u);

  config.mutable_planner_options()->set_avoid_revisits_after(5);
  auto chosen = FromProto(config);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_EQ(chosen->options.avoid_revisits_after, 5);

  config.mutable_planner_options()->set_avoid_revisits_after(4'000'000'000u);
  auto bad = FromProto(config);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("avoid_revisits_after"), std::string::npos);
}

TEST(SessionConfigConvertTest, ATargetGivenByImagesWeighsMissesBySize) {
  v1::SessionConfig config = Table();
  auto measured = FromProto(config);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_EQ(measured->options.model.detection_full_pixels, 0.0);  // the paper's model

  config.mutable_target()->add_images("not decoded here");
  auto imaged = FromProto(config);
  ASSERT_TRUE(imaged.ok()) << imaged.status();
  EXPECT_GT(imaged->options.model.detection_full_pixels, 0.0);
  // What the server chose is what a client reads back.
  EXPECT_EQ(Complete(config, *imaged).planner_options().detection_full_pixels(),
            imaged->options.model.detection_full_pixels);

  config.mutable_planner_options()->set_detection_full_pixels(1.0);  // off for any real object
  auto chosen = FromProto(config);
  ASSERT_TRUE(chosen.ok()) << chosen.status();
  EXPECT_EQ(chosen->options.model.detection_full_pixels, 1.0);

  for (const double bad_value : {-1.0, std::nan("")}) {
    config.mutable_planner_options()->set_detection_full_pixels(bad_value);
    auto bad = FromProto(config);
    EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(bad.status().message().find("detection_full_pixels"), std::string::npos);
  }
}

}  // namespace
}  // namespace ferret::server

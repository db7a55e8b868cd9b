// ferret-wrap-pcd: one real cloud (a PCD file of a tabletop, e.g. python3-pcl's) as a one-frame
// recording (recording.h) that `ferret-sim --replay` streams through ferretd. The cloud's
// surroundings are unknown, so they are stated from the cloud itself: its dominant plane is a
// table top at --table-height in the map, the camera stands where the plane puts it, the robot's
// base below the camera facing the way it looks, the workspace bounds enclose what stands on
// the plane, and the target's reference image is a crop of one of those objects (the one shaped
// like --target-model, or the largest). Prints the stated camera and the objects as JSON.
#include <cmath>
#include <cstdio>
#include <string>

#include <google/protobuf/util/json_util.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "client/sensor_frame_packing.h"
#include "client/sim/recording.h"
#include "perception/image.h"
#include "perception/object_box.h"
#include "perception/pcd_io.h"
#include "perception/real_scene.h"

namespace {

namespace v1 = ferret::v1;
namespace perception = ferret::perception;

int Fail(const std::string& message, int code = 1) {
  std::fprintf(stderr, "ferret-wrap-pcd: %s\n", message.c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ferret-wrap-pcd: a real tabletop cloud as a one-frame recording"};
  std::string pcd, out_dir, target_model;
  double table_height = 0.75;
  app.add_option("pcd", pcd, "the PCD file (organized, camera frame)")->required();
  app.add_option("--out", out_dir, "the recording's directory")->required();
  app.add_option("--target-model", target_model,
                 "PCD of the target object alone: the target is the object shaped like it "
                 "(default: the object with the most points)");
  app.add_option("--table-height", table_height, "map height of the cloud's dominant plane");
  CLI11_PARSE(app, argc, argv);

  auto cloud = perception::LoadPcd(pcd);
  if (!cloud.ok()) return Fail(std::string(cloud.status().message()), 2);
  if (!cloud->organized()) return Fail(pcd + " is not organized (needed to fit its camera)", 2);
  // Sensor frames are in the optical frame (x right, y down, z forward). A file in another
  // convention (an OpenGL-style camera looking down -z) shows as negative fitted focal
  // lengths: its axes are turned into the optical frame, which keeps every pixel.
  const perception::RealSceneResult fitted = perception::SegmentRealScene(*cloud, {});
  if (!fitted.status.ok()) return Fail(std::string(fitted.status.message()));
  int valid = 0, behind = 0;
  for (const Eigen::Vector3f& p : cloud->points) {
    if (!p.allFinite()) continue;
    ++valid;
    behind += p.z() < 0 ? 1 : 0;
  }
  const float sz = 2 * behind > valid ? -1.0F : 1.0F;
  const float sx = (fitted.intrinsics.fx < 0 ? -1.0F : 1.0F) * sz;
  const float sy = (fitted.intrinsics.fy < 0 ? -1.0F : 1.0F) * sz;
  const bool turned = sx != 1.0F || sy != 1.0F || sz != 1.0F;
  if (turned) {
    if (sx * sy * sz < 0) {
      return Fail(pcd + "'s axes are a mirror image of a camera's: not a frame a sensor takes");
    }
    for (Eigen::Vector3f& p : cloud->points)
      p = Eigen::Vector3f(sx * p.x(), sy * p.y(), sz * p.z());
  }
  const perception::RealSceneResult scene =
      turned ? perception::SegmentRealScene(*cloud, {}) : fitted;
  if (!scene.status.ok()) return Fail(std::string(scene.status.message()));
  if (scene.clusters.empty()) return Fail("nothing stands on the cloud's dominant plane");

  // Map = the plane's frame raised to the table height; the camera is where that puts it.
  Eigen::Isometry3d camera_in_map = perception::PlaneAlignedFrame(scene.plane);
  camera_in_map.pretranslate(Eigen::Vector3d(0, 0, table_height));
  // The file's z may point away from the scene (FitIntrinsics allows either sign): the optical
  // axis is wherever the points are.
  const Eigen::Vector3d forward_cam =
      scene.clusters.front().points.front().normalized();  // a point the camera sees
  const Eigen::Vector3d eye = camera_in_map.translation();
  Eigen::Vector3d look = camera_in_map.linear() * forward_cam;
  look.z() = 0;
  if (look.norm() < 1e-6) look = Eigen::Vector3d::UnitX();
  const double yaw = std::atan2(look.y(), look.x());
  const Eigen::Isometry3d base = Eigen::Translation3d(eye.x(), eye.y(), 0.0) *
                                 Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d camera_in_base = base.inverse() * camera_in_map;

  // The objects in the map, the bounds around them, a table under them.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  for (const ferret::world::Box& b : scene.boxes) {
    const Eigen::Vector3d c = b.center + Eigen::Vector3d(0, 0, table_height);
    const double r = 0.5 * std::hypot(b.extents.x(), b.extents.y());
    lo = lo.cwiseMin(c - Eigen::Vector3d(r, r, b.extents.z() / 2));
    hi = hi.cwiseMax(c + Eigen::Vector3d(r, r, b.extents.z() / 2));
  }
  v1::SessionConfig config;
  v1::Workspace* ws = config.mutable_workspace();
  const double margin = 0.15;
  ws->mutable_bounds()->mutable_min()->set_x(lo.x() - margin);
  ws->mutable_bounds()->mutable_min()->set_y(lo.y() - margin);
  ws->mutable_bounds()->mutable_min()->set_z(table_height - 0.02);
  ws->mutable_bounds()->mutable_max()->set_x(hi.x() + margin);
  ws->mutable_bounds()->mutable_max()->set_y(hi.y() + margin);
  ws->mutable_bounds()->mutable_max()->set_z(hi.z() + 0.3);
  v1::Furniture* table = ws->add_furniture();
  table->set_name("table");
  table->set_kind(v1::Furniture::KIND_TABLE);
  table->mutable_box()->mutable_center()->set_x((lo.x() + hi.x()) / 2);
  table->mutable_box()->mutable_center()->set_y((lo.y() + hi.y()) / 2);
  table->mutable_box()->mutable_center()->set_z(table_height / 2);
  table->mutable_box()->mutable_extents()->set_x(hi.x() - lo.x() + 2 * margin);
  table->mutable_box()->mutable_extents()->set_y(hi.y() - lo.y() + 2 * margin);
  table->mutable_box()->mutable_extents()->set_z(table_height);
  v1::BasePose* pose = ws->add_base_poses();
  pose->set_name("recorded");
  pose->mutable_pose()->set_x(base.translation().x());
  pose->mutable_pose()->set_y(base.translation().y());
  pose->mutable_pose()->set_yaw(yaw);
  // A second pose and preset, so that the planner has views to choose from (with only the
  // recorded one it can merely remove or declare, and a session of one configuration ends).
  v1::BasePose* side = ws->add_base_poses();
  side->set_name("side");
  side->mutable_pose()->set_x(base.translation().x() - 0.4 * std::sin(yaw));
  side->mutable_pose()->set_y(base.translation().y() + 0.4 * std::cos(yaw));
  side->mutable_pose()->set_yaw(yaw);
  ws->add_head_presets()->set_name("recorded");
  v1::HeadPreset* down = ws->add_head_presets();
  down->set_name("down");
  down->set_tilt(0.3);
  ws->add_lift_levels()->set_name("recorded");
  config.mutable_robot()->set_name("fetch");

  // The target: shaped like the model, or the largest object; its crop is the reference image.
  int target = 0;
  if (!target_model.empty()) {
    auto model = perception::LoadPcd(target_model);
    if (!model.ok()) return Fail(std::string(model.status().message()), 2);
    target = perception::MatchClusterByShape(scene, *model);
    if (target < 0) return Fail("no object is shaped like " + target_model);
  } else {
    for (std::size_t k = 1; k < scene.clusters.size(); ++k) {
      if (scene.clusters[k].points.size() > scene.clusters[target].points.size()) {
        target = static_cast<int>(k);
      }
    }
  }
  config.mutable_target()->add_images(
      perception::EncodePng(perception::ClusterCrop(scene, target, 0.8, 10.0)));

  v1::Observation o;
  o.mutable_robot()->mutable_base_pose()->set_x(base.translation().x());
  o.mutable_robot()->mutable_base_pose()->set_y(base.translation().y());
  o.mutable_robot()->mutable_base_pose()->set_yaw(yaw);
  const perception::Image colours = perception::ColourImage(*cloud);
  *o.mutable_sensor_frame() = ferret::client::PackSensorFrame(
      cloud->points, cloud->width, cloud->height, colours.bgr, scene.intrinsics, camera_in_base);
  if (cloud->rgb.empty()) o.mutable_sensor_frame()->clear_image();  // no colours: no image

  auto writer = ferret::client::RecordingWriter::Create(out_dir, config);
  if (!writer.ok()) return Fail(std::string(writer.status().message()), 2);
  if (absl::Status s = writer->Add(o); !s.ok()) return Fail(std::string(s.message()));

  nlohmann::json objects = nlohmann::json::array();
  for (std::size_t k = 0; k < scene.boxes.size(); ++k) {
    const auto& b = scene.boxes[k];
    objects.push_back({{"points", scene.clusters[k].points.size()},
                       {"extents", {b.extents.x(), b.extents.y(), b.extents.z()}},
                       {"target", static_cast<int>(k) == target}});
  }
  const nlohmann::json j = {{"recording", out_dir},
                            {"camera_height", eye.z()},
                            {"camera_to_plane", eye.z() - table_height},
                            {"fx", scene.intrinsics.fx},
                            {"axes_turned", turned},
                            {"plane_inliers", scene.plane.inliers},
                            {"objects", objects}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

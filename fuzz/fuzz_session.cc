#include "fuzz/fuzz_session.h"

#include <cstdio>
#include <cstdlib>

#include "client/convert/scene_convert.h"
#include "client/sensor_frame_packing.h"
#include "sim/measurement_world.h"
#include "sim/render/scene_renderer.h"
#include "sim/scene_yaml.h"

namespace ferret::fuzz {

const sim::Scene& FuzzScene() {
  static const sim::Scene scene = [] {
    auto loaded = sim::LoadSceneFile(std::string(FERRET_SOURCE_DIR) + "/scenes/table_2.yaml");
    if (!loaded.ok()) {
      std::fprintf(stderr, "fuzz: %s\n", std::string(loaded.status().message()).c_str());
      std::abort();
    }
    return *std::move(loaded);
  }();
  return scene;
}

v1::SessionConfig FuzzConfig(bool target_images) {
  v1::SessionConfig config = client::SessionConfigFor(FuzzScene());
  config.set_seed(7);
  config.mutable_default_budget()->set_simulations(20);
  if (target_images) {
    auto renderer = sim::SceneRenderer::Create(FuzzScene(), {});
    if (!renderer.ok()) std::abort();
    for (const perception::Image& im : (*renderer)->TargetImages(3, 0.45)) {
      config.mutable_target()->add_images(perception::EncodePng(im));
    }
  }
  return config;
}

const server::DomainConfig& FuzzDomain(bool target_images) {
  static const server::DomainConfig plain = *server::FromProto(FuzzConfig(false));
  static const server::DomainConfig with_images = *server::FromProto(FuzzConfig(true));
  return target_images ? with_images : plain;
}

v1::Observation FuzzMeasurements() {
  auto world = sim::MeasurementWorld::Create(FuzzScene(), {}, 1);
  if (!world.ok()) std::abort();
  return client::ToObservation((*world)->Observe(), FuzzScene().workspace, 0);
}

v1::Observation FuzzSensorFrame(int stride) {
  const sim::Scene& scene = FuzzScene();
  auto renderer = sim::SceneRenderer::Create(scene, {});
  if (!renderer.ok()) std::abort();
  const world::Configuration c = scene.workspace.initial;
  const world::Camera camera = scene.workspace.CameraAt(c);
  world::Rng rng(3);
  const sim::RenderedFrame frame = (*renderer)->Render(camera, {}, &rng);
  const int w = static_cast<int>(frame.cloud.width) / stride;
  const int h = static_cast<int>(frame.cloud.height) / stride;
  std::vector<Eigen::Vector3f> points;
  std::vector<std::uint8_t> bgr;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * stride) * frame.cloud.width +
                            static_cast<std::size_t>(x * stride);
      points.push_back(frame.cloud.points[i]);
      bgr.insert(bgr.end(), frame.image.bgr.begin() + static_cast<std::ptrdiff_t>(i * 3),
                 frame.image.bgr.begin() + static_cast<std::ptrdiff_t>(i * 3 + 3));
    }
  }
  world::Intrinsics in = camera.intrinsics();
  in.width = w;
  in.height = h;
  in.fx /= stride;
  in.fy /= stride;
  in.cx /= stride;
  in.cy /= stride;
  const world::BasePose& b = scene.workspace.base_poses[static_cast<std::size_t>(c.base)];
  const Eigen::Isometry3d base =
      Eigen::Translation3d(b.x, b.y, 0.0) * Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ());
  v1::Observation o = FuzzMeasurements();
  o.clear_measurements();
  *o.mutable_sensor_frame() =
      client::PackSensorFrame(points, static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h),
                              bgr, in, base.inverse() * camera.camera_to_map());
  return o;
}

}  // namespace ferret::fuzz

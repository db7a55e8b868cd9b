// SceneRenderer: the sensor-level simulator's camera. For a camera pose in a scene it ray casts
// the floor, the furniture and the objects still present (boxes and upright cylinders) with
// textured faces, and returns what an RGB-D camera would: a BGR image and an organized point
// cloud in the camera's optical frame (NaN where nothing is within range), with Kinect-like
// depth noise (sigma(z) = a + b (z - 0.4)^2, after Nguyen et al. 2012) when a generator is given.
//
// Thread-safety: Render and TargetImages are const and may run concurrently.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "perception/image.h"
#include "perception/point_cloud.h"
#include "sim/scene.h"
#include "world/geometry.h"
#include "world/rng.h"

namespace ferret::sim {

struct RenderOptions {
  double depth_noise_base = 0.0012;       // a, metres
  double depth_noise_quadratic = 0.0019;  // b, 1/metre
  bool floor = true;                      // a floor at z = 0
  int texture_size = 256;
  double texture_tile = 0.16;      // metres one texture covers on a face (then it repeats)
  std::uint64_t texture_seed = 1;  // textures per object name and this seed

  absl::Status Validate() const;
};

// Who a pixel shows, for tests and figures.
inline constexpr int kPixelNothing = -1;
inline constexpr int kPixelFloor = -2;
inline constexpr int kPixelFurniture = -3;

struct RenderedFrame {
  perception::Image image;
  perception::PointCloud cloud;  // organized, image-sized, camera optical frame
  std::vector<int> labels;       // per pixel: the object's scene index, or a kPixel* value
};

class SceneRenderer {
 public:
  static absl::StatusOr<std::unique_ptr<SceneRenderer>> Create(const Scene& scene,
                                                               const RenderOptions& options);
  ~SceneRenderer();

  // `present[i]` says whether scene object i is still there (empty: all are). Noise is drawn
  // from `rng` when it is not null.
  RenderedFrame Render(const world::Camera& camera, const std::vector<bool>& present,
                       world::Rng* rng) const;

  // For each scene object, the pixels it would cover in `camera`'s image with nothing in front
  // of it (to tell how much of it a frame shows), counted on an image grown by `margin` pixels
  // on every side, so that an object mostly outside the frame counts its whole area.
  std::vector<int> UnoccludedPixels(const world::Camera& camera, int margin = 0) const;

  // Reference images of the target as a user would photograph it: the target alone, from
  // `count` directions around it at `distance` metres, slightly from above, cropped to it. A
  // target whose largest side would span fewer than kMinTargetPixels from there is
  // photographed closer, as a phone would, until it does (less what a view foreshortens).
  static constexpr double kMinTargetPixels = 120;
  std::vector<perception::Image> TargetImages(int count, double distance) const;

  const Scene& scene() const;

 private:
  struct Impl;
  explicit SceneRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ferret::sim

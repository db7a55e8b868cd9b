// Perception on a real cloud of unknown surroundings (no workspace, no robot pose): the
// dominant plane is the support, what stands on it is clustered, boxes are fitted upright on
// the plane. Used by the real-data tests and ferret-perfbench --real.
#pragma once

#include <vector>

#include "absl/status/status.h"
#include "perception/image.h"
#include "perception/point_cloud.h"
#include "perception/segmentation.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::perception {

struct RealSceneResult {
  absl::Status status;
  Plane plane;                    // camera frame
  std::vector<Cluster> clusters;  // camera frame; indices into the valid points
  std::vector<world::Box> boxes;  // in the plane's frame (PlaneAlignedFrame)
  std::vector<int> pixel_of;      // valid point index -> pixel index
  Image image;                    // the cloud's colours on its grid
  world::Intrinsics intrinsics;   // fitted to the organized cloud
  std::vector<int> Pixels(const Cluster& c) const;
};

// The cluster whose oriented extents (sorted, from the principal axes) are closest to those of
// `model` (an object's cloud in any frame), or -1.
int MatchClusterByShape(const RealSceneResult& scene, const PointCloud& model);

// The image crop of cluster `k` (its pixels' bounding rectangle), scaled by `scale` and
// rotated by `degrees` about its centre: a reference image of that object that is not the very
// same pixels.
Image ClusterCrop(const RealSceneResult& scene, int k, double scale, double degrees);

// `cloud` must be organized. Clusters larger than options.max_object_size are not objects, nor
// are slivers (fewer than `min_points` points, thinner than 2 cm or lower than 3 cm: the
// support's ragged edge).
RealSceneResult SegmentRealScene(const PointCloud& cloud, const SegmentationOptions& options,
                                 int min_points = 300);

// Pinhole intrinsics of an organized cloud by least squares on u = fx x / z + cx (and v);
// works whichever sign the file gives z.
world::Intrinsics FitIntrinsics(const PointCloud& cloud);

// An image of an object from its cloud: the points projected with `intrinsics`, cropped to
// where they fall, holes closed. The colours come from `colours_from` at the projected pixels
// when given (a cloud cut from that image's frame), else from the cloud's own colours.
Image ProjectToImage(const PointCloud& cloud, const world::Intrinsics& intrinsics,
                     const Image* colours_from = nullptr);

}  // namespace ferret::perception

// What a real sensor's cloud may look like that perception's stages do not take as they are:
// a cloud in millimetres (depth drivers that publish raw units), and an unorganized cloud
// (a stereo or laser pipeline that dropped the image grid, a PCD file of points). Both are
// brought to the form the stages need: metres, organized on the camera's image grid.
//
// Organizing projects every point through the pinhole intrinsics and keeps, per pixel, the
// nearest point (a z-buffer); pixels no point falls on are NaN, so carving treats them as
// unobserved. A point behind the camera or outside the image is dropped.
#pragma once

#include <cstddef>

#include "absl/status/statusor.h"
#include "perception/point_cloud.h"
#include "world/camera.h"

namespace ferret::perception {

// 1 for a cloud in metres, 0.001 for one in millimetres: decided by the median depth (z) of the
// valid points among about 4096 evenly spaced ones, which no depth camera of a tabletop robot
// puts beyond 30 m (a millimetre cloud has it in the hundreds or thousands). 1 when none of
// them is valid.
double CloudUnitScale(const PointCloud& cloud);

// Multiplies every coordinate by `scale` (colours and shape kept).
void ScaleCloud(PointCloud* cloud, double scale);

// `cloud` (organized or not) on `intrinsics`' image grid (width x height). INVALID_ARGUMENT
// when no point lands in the image (wrong intrinsics or frame). `dropped` (optional) gets the
// points that fell outside the image, behind the camera, or behind a nearer point of the
// same pixel.
absl::StatusOr<PointCloud> OrganizeOnImageGrid(const PointCloud& cloud,
                                               const world::Intrinsics& intrinsics,
                                               std::size_t* dropped = nullptr);

}  // namespace ferret::perception

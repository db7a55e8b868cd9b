// Geometry of the world the planner, perception and the simulator share: boxes whose vertical
// axis is the map's z axis, their octants, and ray casting against them (the camera is in
// camera.h).
//
// Frames and units as in the wire API (ferret/v1/geometry.proto): metres, radians, right-handed
// map frame with z up; the camera's optical frame has z forward, x right, y down.
// All functions are pure and thread-safe.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Geometry>

namespace ferret::world {

// An upright box: centre (map frame), yaw about +z, full side lengths along its own axes.
struct Box {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double yaw = 0.0;
  Eigen::Vector3d extents = Eigen::Vector3d::Ones();

  // The map-frame point of box-frame coordinates `p` (relative to the centre).
  Eigen::Vector3d ToMap(const Eigen::Vector3d& p) const;
  // The box-frame coordinates of map point `p`.
  Eigen::Vector3d ToBox(const Eigen::Vector3d& p) const;
  bool Contains(const Eigen::Vector3d& p, double margin = 0.0) const;
  // Whether the footprint (the box seen from above) contains map point (x, y).
  bool FootprintContains(double x, double y) const;
};

// A box with its rotation worked out once (cos and sin of the yaw), for loops that test many
// points or rays against the same box: the same arithmetic as Box's own methods, so the
// results are identical, without a sin and a cos per call.
struct PreparedBox {
  PreparedBox() = default;
  explicit PreparedBox(const Box& box)
      : center(box.center), half(box.extents * 0.5), c(std::cos(box.yaw)), s(std::sin(box.yaw)) {}

  Eigen::Vector3d ToBox(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - center;
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z()};
  }
  Eigen::Vector3d ToMap(const Eigen::Vector3d& p) const {
    return center + Eigen::Vector3d(c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z());
  }
  bool FootprintContains(double x, double y) const {
    const Eigen::Vector3d q = ToBox({x, y, center.z()});
    return std::abs(q.x()) <= half.x() && std::abs(q.y()) <= half.y();
  }

  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Constant(0.5);  // half side lengths
  double c = 1.0, s = 0.0;                                // cos and sin of the yaw
};

// Octant i of a box is i = ix + 2*iy + 4*iz, with ix (iy, iz) = 1 for the + half along the
// box's x (y, z) axis; the same numbering as ObjectMeasurement.visible_octants.
inline constexpr int kOctants = 8;
Eigen::Vector3d OctantCenter(const Box& box, int octant);
// The same for a prepared box.
Eigen::Vector3d OctantCenter(const PreparedBox& box, int octant);
// Whether `eye` (map frame) sees an outer face of octant `octant`: it lies beyond one of the
// three box faces the octant touches. When none faces it, the box itself hides the octant.
bool OctantFaces(const PreparedBox& box, int octant, const Eigen::Vector3d& eye);

// Distance along the ray `origin + t * direction` (direction of unit length) at which it
// enters `box`, if it does for some t in (0, max_t); the slab method in the box's frame.
bool RayHitsBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t,
                const Box& box, double* t_enter = nullptr);
bool RayHitsBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t,
                const PreparedBox& box, double* t_enter = nullptr);

// The share of `inner`'s volume that lies inside `outer`, in [0, 1]: the share of the centres
// of an 8 x 8 x 8 grid of equal cells of `inner` that `outer` contains (exact to 1/512 for
// boxes of one yaw whose faces fall on the grid, a close estimate otherwise).
double ShareInside(const Box& inner, const Box& outer);

}  // namespace ferret::world

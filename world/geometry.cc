#include "world/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ferret::world {

Eigen::Vector3d Box::ToMap(const Eigen::Vector3d& p) const { return PreparedBox(*this).ToMap(p); }

Eigen::Vector3d Box::ToBox(const Eigen::Vector3d& p) const { return PreparedBox(*this).ToBox(p); }

bool Box::Contains(const Eigen::Vector3d& p, double margin) const {
  const Eigen::Vector3d q = ToBox(p);
  const Eigen::Vector3d h = extents * 0.5 + Eigen::Vector3d::Constant(margin);
  return std::abs(q.x()) <= h.x() && std::abs(q.y()) <= h.y() && std::abs(q.z()) <= h.z();
}

bool Box::FootprintContains(double x, double y) const {
  return PreparedBox(*this).FootprintContains(x, y);
}

Eigen::Vector3d OctantCenter(const PreparedBox& box, int octant) {
  // A quarter of the side length is half of the half length.
  const Eigen::Vector3d q(((octant & 1) ? 0.5 : -0.5) * box.half.x(),
                          ((octant & 2) ? 0.5 : -0.5) * box.half.y(),
                          ((octant & 4) ? 0.5 : -0.5) * box.half.z());
  return box.ToMap(q);
}

bool OctantFaces(const PreparedBox& box, int octant, const Eigen::Vector3d& eye) {
  const Eigen::Vector3d q = box.ToBox(eye);
  for (int axis = 0; axis < 3; ++axis) {
    const double side = ((octant >> axis) & 1) ? 1.0 : -1.0;
    if (side * q[axis] > box.half[axis]) return true;
  }
  return false;
}

Eigen::Vector3d OctantCenter(const Box& box, int octant) {
  return OctantCenter(PreparedBox(box), octant);
}

bool RayHitsBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t,
                const PreparedBox& box, double* t_enter) {
  const Eigen::Vector3d o = box.ToBox(origin);
  const double c = box.c, s = box.s;
  const Eigen::Vector3d d(c * direction.x() + s * direction.y(),
                          -s * direction.x() + c * direction.y(), direction.z());
  const Eigen::Vector3d& h = box.half;
  double t0 = 0.0, t1 = max_t;
  for (int axis = 0; axis < 3; ++axis) {
    if (std::abs(d[axis]) < 1e-12) {
      if (std::abs(o[axis]) > h[axis]) return false;
      continue;
    }
    const double inv = 1.0 / d[axis];
    double near = (-h[axis] - o[axis]) * inv;
    double far = (h[axis] - o[axis]) * inv;
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
    if (t0 > t1) return false;
  }
  if (t0 <= 0.0 && t1 >= max_t) {
    // The whole segment is inside the box (origin inside): counts as a hit at 0.
    if (t_enter != nullptr) *t_enter = 0.0;
    return true;
  }
  if (t_enter != nullptr) *t_enter = t0;
  return t0 < max_t;
}

bool RayHitsBox(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double max_t,
                const Box& box, double* t_enter) {
  return RayHitsBox(origin, direction, max_t, PreparedBox(box), t_enter);
}

double ShareInside(const Box& inner, const Box& outer) {
  constexpr int kCells = 8;
  const PreparedBox in(inner), out(outer);
  int inside = 0;
  for (int i = 0; i < kCells; ++i) {
    for (int j = 0; j < kCells; ++j) {
      for (int k = 0; k < kCells; ++k) {
        const Eigen::Vector3d cell((i + 0.5) / kCells - 0.5, (j + 0.5) / kCells - 0.5,
                                   (k + 0.5) / kCells - 0.5);
        const Eigen::Vector3d q = out.ToBox(in.ToMap(cell.cwiseProduct(inner.extents)));
        if ((q.cwiseAbs().array() <= out.half.array()).all()) ++inside;
      }
    }
  }
  return static_cast<double>(inside) / (kCells * kCells * kCells);
}

}  // namespace ferret::world

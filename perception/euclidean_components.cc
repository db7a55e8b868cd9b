#include "perception/euclidean_components.h"

#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace ferret::perception {

// Found through a hash grid of `tolerance`-sized cells (a point's neighbours lie in the 27 cells
// around its own). The same components as PCL's EuclideanClusterExtraction, without its kd-tree
// radius searches, which took 100-190 ms on the 20-35k object points of a fused table map.
std::vector<std::vector<int>> EuclideanComponents(const std::vector<Eigen::Vector3d>& points,
                                                  const std::vector<int>& subset,
                                                  double tolerance) {
  auto cell_of = [tolerance](const Eigen::Vector3d& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / tolerance)),
                           static_cast<int>(std::floor(p.y() / tolerance)),
                           static_cast<int>(std::floor(p.z() / tolerance)));
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<std::int64_t>(c.x() & 0x1FFFFF) << 42) |
           (static_cast<std::int64_t>(c.y() & 0x1FFFFF) << 21) |
           static_cast<std::int64_t>(c.z() & 0x1FFFFF);
  };
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  grid.reserve(subset.size());
  for (std::size_t k = 0; k < subset.size(); ++k) {
    grid[key(cell_of(points[static_cast<std::size_t>(subset[k])]))].push_back(static_cast<int>(k));
  }
  const double tol2 = tolerance * tolerance;
  std::vector<bool> seen(subset.size(), false);
  std::vector<std::vector<int>> out;
  std::vector<int> queue;
  for (std::size_t start = 0; start < subset.size(); ++start) {
    if (seen[start]) continue;
    seen[start] = true;
    queue.assign(1, static_cast<int>(start));
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Eigen::Vector3d& p =
          points[static_cast<std::size_t>(subset[static_cast<std::size_t>(queue[q])])];
      const Eigen::Vector3i c = cell_of(p);
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = grid.find(key(c + Eigen::Vector3i(dx, dy, dz)));
            if (it == grid.end()) continue;
            for (int k : it->second) {
              if (seen[static_cast<std::size_t>(k)]) continue;
              const Eigen::Vector3d& r =
                  points[static_cast<std::size_t>(subset[static_cast<std::size_t>(k)])];
              if ((r - p).squaredNorm() > tol2) continue;
              seen[static_cast<std::size_t>(k)] = true;
              queue.push_back(k);
            }
          }
        }
      }
    }
    std::vector<int> members;
    members.reserve(queue.size());
    for (int k : queue) members.push_back(subset[static_cast<std::size_t>(k)]);
    out.push_back(std::move(members));
  }
  return out;
}

}  // namespace ferret::perception

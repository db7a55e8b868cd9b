// Euclidean clusters: the connected components of "within `tolerance`" (PCL's definition in
// EuclideanClusterExtraction), without a size limit.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace ferret::perception {

// Components of the points `subset` indexes in `points`; each is a list of indices into
// `points`, in the order the search met them (deterministic for a given input).
std::vector<std::vector<int>> EuclideanComponents(const std::vector<Eigen::Vector3d>& points,
                                                  const std::vector<int>& subset, double tolerance);

}  // namespace ferret::perception

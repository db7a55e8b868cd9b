// Map fusion (appendix C): frames are fused into one voxelized cloud of the workspace in the map
// frame, so that objects seen from several poses are segmented from all their views. Space the
// current frame sees through is carved out, which is how a removed object leaves the map.
// Memory is bounded by `max_voxels`: beyond it new voxels are dropped and saturated() says so.
// The voxels are kept in an order that follows from the map's history alone and that
// Serialize/Deserialize carry over, so that a restored map segments the next frame exactly as
// the original does (the planner's belief, rebuilt on a restart, depends on it).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/container/flat_hash_map.h"
#include "absl/status/status.h"
#include "perception/point_cloud.h"
#include "world/byte_codec.h"
#include "world/camera.h"
#include "world/geometry.h"

namespace ferret::perception {

struct FusionOptions {
  double voxel_size = 0.005;         // metres
  std::size_t max_voxels = 300'000;  // about 12 MB
  double carve_margin = 0.02;        // a voxel is free when seen through by more than this

  absl::Status Validate() const;
};

class VoxelMap {
 public:
  explicit VoxelMap(const FusionOptions& options) : options_(options) {}

  // Adds map-frame points (colours 0x00RRGGBB, or empty). Returns how many were dropped
  // because the map is full.
  std::size_t Insert(const std::vector<Eigen::Vector3d>& points,
                     const std::vector<std::uint32_t>& rgb);
  // Removes the voxels the organized camera-frame `cloud`, taken by `camera`, sees through.
  // Returns how many were removed.
  std::size_t Carve(const world::Camera& camera, const PointCloud& cloud);
  // Removes the voxels whose centroid lies within `margin` of `box` (an object taken away:
  // its unseen back would otherwise stay in the map). Returns how many were removed.
  std::size_t EraseInside(const world::Box& box, double margin);
  void Clear() {
    voxels_.clear();
    index_.clear();
  }

  // The voxels' centroids and mean colours.
  std::vector<Eigen::Vector3d> Points() const;
  std::vector<std::uint32_t> Colours() const;
  std::size_t size() const { return voxels_.size(); }
  bool saturated() const { return saturated_; }
  std::size_t memory_bytes() const;
  // The key of the voxel holding map point `p` (a voxel's centroid lies in its own voxel).
  std::int64_t Key(const Eigen::Vector3d& p) const;
  // The index along one axis of the cell holding `coordinate`.
  std::int64_t Cell(double coordinate) const;

  // The voxels as bytes, and back (INVALID_ARGUMENT for bytes that are not such a map).
  // Serialize(w) writes the same bytes to `w` as they are made (a writer with a sink holds
  // no copy of them); SerializedSize() is their count, without making them.
  std::string Serialize() const;
  void Serialize(world::ByteWriter& w) const;
  std::uint64_t SerializedSize() const;
  absl::Status Deserialize(std::string_view bytes);

 private:
  struct Voxel {
    float sx = 0, sy = 0, sz = 0;  // sums of the coordinates
    std::uint32_t count = 0;
    std::uint32_t r = 0, g = 0, b = 0;
  };
  static Eigen::Vector3d Centroid(const Voxel& v) {
    return Eigen::Vector3d(v.sx, v.sy, v.sz) / v.count;
  }
  // Erases the voxels whose centroid `gone` holds; returns how many.
  template <typename Gone>
  std::size_t EraseWhere(const Gone& gone) {
    std::vector<std::size_t> doomed;
    for (std::size_t i = 0; i < voxels_.size(); ++i) {
      if (gone(Centroid(voxels_[i].second))) doomed.push_back(i);
    }
    EraseAt(doomed);
    return doomed.size();
  }
  // Erases the voxels at `ascending` (indices into voxels_, increasing): each is replaced by
  // the last voxel, from the highest index down, so the order left depends only on which went.
  void EraseAt(const std::vector<std::size_t>& ascending);

  FusionOptions options_;
  // Key and voxel; a deque, so that the map grows by blocks and never copies itself into a
  // buffer twice its size (a frame adds tens of thousands of voxels).
  std::deque<std::pair<std::int64_t, Voxel>> voxels_;
  absl::flat_hash_map<std::int64_t, std::uint32_t> index_;  // key -> position in voxels_
  bool saturated_ = false;
};

}  // namespace ferret::perception

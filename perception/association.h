// Data association (appendix C): clusters of successive frames are matched to tracks with
// stable ids, greedily, the most alike pairs first. Two cues make a pair:
//  - shared voxels: each track keeps a sample of the fused map's voxels its latest cluster
//    held; a cluster holding at least `min_shared` of them is the same object, however far
//    its box has moved (an object seen more fully, the half of a board another view shows,
//    an object joined to a neighbour in one frame and apart again in the next: the map's
//    voxels stay where they are while the boxes fitted to them move). Pairs rank by the
//    share, then by distance. A matched track takes the cluster's voxels as its sample,
//    unless the cluster holds the voxels of other tracks too (objects joined for a frame);
//  - geometry, for clusters without voxels (a frame that was not fused, a track restored
//    from a state that kept none), for a cluster holding some but too few of a track's voxels
//    (a part of an object its cluster was cut differently from), and for all of them when
//    `min_shared` is 0: the centres within `max_distance`, or either box's footprint holding
//    the other's centre. Never for a cluster holding none of the track's voxels. These pairs
//    rank after every voxel pair, by distance.
// A live track the frame did not continue ends as a part of another (merged()) when at least
// kMergeShared of its voxels lie in the cluster that continued the other, at least
// kMergeInside of its box lies in that cluster's box, and it either lay as much inside the
// other's box before the frame or one of the two was cut off the other (Track::parent): the pieces
// of one object a view cut it into, seen whole again. An object that only joined a
// neighbour's cluster for a frame stays: it stood outside the neighbour's box, and its first
// cluster held none of the neighbour's voxels.
// An unmatched cluster starts a new track (new ids in the order of the boxes' centres, so that
// they do not depend on the order the clusters come in). Ids start at `first_id` and are never
// reused. A retired track (the robot took its object away) is matched no more: what is seen
// where it stood afterwards is another object and starts a track of its own.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "world/geometry.h"

namespace ferret::perception {

struct Track {
  std::uint64_t id = 0;
  world::Box box;  // the latest estimate
  int frames_seen = 0;
  // At most Tracker::kVoxelSample keys of the latest cluster's voxels, sorted.
  std::vector<std::int64_t> voxels;
  // The live track whose voxels the first cluster held the largest share of (a piece cut off
  // that track's object), or 0.
  std::uint64_t parent = 0;
};

// One cluster of a frame.
struct Observed {
  world::Box box;
  std::vector<std::int64_t> voxels;  // the keys of the cluster's voxels, sorted; may be empty
};

class Tracker {
 public:
  static constexpr std::size_t kVoxelSample = 64;
  static constexpr double kMergeShared = 0.5;
  static constexpr double kMergeInside = 0.8;

  // A track that ended as a part of another.
  struct Merge {
    std::uint64_t part = 0;
    std::uint64_t into = 0;
  };

  explicit Tracker(double max_distance = 0.06, std::uint64_t first_id = 1, double min_shared = 0.3)
      : max_distance_(max_distance), min_shared_(min_shared), next_id_(first_id) {}

  // The track id of each cluster, in order.
  std::vector<std::uint64_t> Associate(const std::vector<Observed>& clusters);
  // The same for boxes alone (geometry only).
  std::vector<std::uint64_t> Associate(const std::vector<world::Box>& boxes);

  // The tracks the last Associate call ended as parts of others, in track order.
  const std::vector<Merge>& merged() const { return merged_; }

  // Ends track `id`; returns its last box, or nullopt for an id that is not a live track.
  std::optional<world::Box> Retire(std::uint64_t id);

  const std::vector<Track>& tracks() const { return tracks_; }
  std::uint64_t next_id() const { return next_id_; }
  // For restoring a saved state.
  void Restore(std::vector<Track> tracks, std::uint64_t next_id) {
    tracks_ = std::move(tracks);
    next_id_ = next_id;
  }

 private:
  double max_distance_;
  double min_shared_;
  std::uint64_t next_id_;
  std::vector<Track> tracks_;
  std::vector<Merge> merged_;
};

}  // namespace ferret::perception

// Data association (appendix C): clusters of successive frames are matched to tracks with
// stable ids, greedily by the distance between box centres (closest pairs first). A pair is a
// candidate when the centres are within `max_distance`, or when either box's footprint holds
// the other's centre (an object seen more fully grows its box and moves its centre); an
// unmatched cluster starts a new track (new ids in the order of the boxes' centres, so that
// they do not depend on the order the boxes come in). Ids start at `first_id` and are
// never reused. A retired track (the robot took its object away) is matched no more: what is
// seen where it stood afterwards is another object and starts a track of its own.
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
};

class Tracker {
 public:
  explicit Tracker(double max_distance = 0.06, std::uint64_t first_id = 1)
      : max_distance_(max_distance), next_id_(first_id) {}

  // The track id of each box, in order.
  std::vector<std::uint64_t> Associate(const std::vector<world::Box>& boxes);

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
  std::uint64_t next_id_;
  std::vector<Track> tracks_;
};

}  // namespace ferret::perception

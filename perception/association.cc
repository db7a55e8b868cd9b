#include "perception/association.h"

#include <algorithm>
#include <tuple>

#include <Eigen/Core>

namespace ferret::perception {

std::vector<std::uint64_t> Tracker::Associate(const std::vector<world::Box>& boxes) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;  // distance, box, track
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    for (std::size_t t = 0; t < tracks_.size(); ++t) {
      const auto& a = boxes[b];
      const auto& k = tracks_[t].box;
      const double d = (a.center - k.center).head<2>().norm();
      const bool overlap = a.FootprintContains(k.center.x(), k.center.y()) ||
                           k.FootprintContains(a.center.x(), a.center.y());
      if (d <= max_distance_ || overlap) pairs.emplace_back(d, b, t);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::uint64_t> ids(boxes.size(), 0);
  std::vector<bool> track_used(tracks_.size(), false);
  for (const auto& [d, b, t] : pairs) {
    if (ids[b] != 0 || track_used[t]) continue;
    ids[b] = tracks_[t].id;
    track_used[t] = true;
    tracks_[t].box = boxes[b];
    ++tracks_[t].frames_seen;
  }
  // New tracks in the order of their boxes' centres, not of the boxes: the clusters come in
  // the fused map's hash order, which a restored map does not share, and the ids must not
  // depend on it.
  std::vector<std::size_t> fresh;
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    if (ids[b] == 0) fresh.push_back(b);
  }
  std::sort(fresh.begin(), fresh.end(), [&boxes](std::size_t a, std::size_t b) {
    const Eigen::Vector3d& p = boxes[a].center;
    const Eigen::Vector3d& q = boxes[b].center;
    return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z());
  });
  for (const std::size_t b : fresh) {
    ids[b] = next_id_++;
    tracks_.push_back(Track{ids[b], boxes[b], 1});
  }
  return ids;
}

std::optional<world::Box> Tracker::Retire(std::uint64_t id) {
  const auto it =
      std::find_if(tracks_.begin(), tracks_.end(), [id](const Track& t) { return t.id == id; });
  if (it == tracks_.end()) return std::nullopt;
  const world::Box box = it->box;
  tracks_.erase(it);
  return box;
}

}  // namespace ferret::perception

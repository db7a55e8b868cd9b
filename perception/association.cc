#include "perception/association.h"

#include <algorithm>
#include <tuple>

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
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    if (ids[b] != 0) continue;
    ids[b] = next_id_++;
    tracks_.push_back(Track{ids[b], boxes[b], 1});
  }
  return ids;
}

}  // namespace ferret::perception

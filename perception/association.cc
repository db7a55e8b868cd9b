#include "perception/association.h"

#include <algorithm>
#include <tuple>

#include <Eigen/Core>

namespace ferret::perception {

namespace {

// The share of `sample` found in `keys` (both sorted), or 0 when either is empty.
double Shared(const std::vector<std::int64_t>& sample, const std::vector<std::int64_t>& keys) {
  if (sample.empty() || keys.empty()) return 0.0;
  std::size_t found = 0;
  for (const std::int64_t k : sample) {
    if (std::binary_search(keys.begin(), keys.end(), k)) ++found;
  }
  return static_cast<double>(found) / static_cast<double>(sample.size());
}

// At most `n` of the sorted `keys`, evenly spaced (the same keys give the same sample).
std::vector<std::int64_t> Sample(const std::vector<std::int64_t>& keys, std::size_t n) {
  if (keys.size() <= n) return keys;
  std::vector<std::int64_t> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(keys[i * keys.size() / n]);
  return out;
}

}  // namespace

std::vector<std::uint64_t> Tracker::Associate(const std::vector<world::Box>& boxes) {
  std::vector<Observed> clusters;
  clusters.reserve(boxes.size());
  for (const world::Box& b : boxes) clusters.push_back({b, {}});
  return Associate(clusters);
}

std::vector<std::uint64_t> Tracker::Associate(const std::vector<Observed>& clusters) {
  // (-share, distance, cluster, track): voxel pairs first, the largest share first.
  std::vector<std::tuple<double, double, std::size_t, std::size_t>> pairs;
  // Clusters holding the voxels of more than one track: objects joined for this frame.
  std::vector<int> voxel_tracks(clusters.size(), 0);
  // The track each cluster holds the largest share of the voxels of (before this frame), the
  // parent of a new track.
  std::vector<std::uint64_t> parent(clusters.size(), 0);
  std::vector<double> parent_share(clusters.size(), 0.0);
  for (std::size_t b = 0; b < clusters.size(); ++b) {
    for (std::size_t t = 0; t < tracks_.size(); ++t) {
      const world::Box& a = clusters[b].box;
      const world::Box& k = tracks_[t].box;
      const double d = (a.center - k.center).head<2>().norm();
      const double shared = Shared(tracks_[t].voxels, clusters[b].voxels);
      if (shared > parent_share[b]) {
        parent_share[b] = shared;
        parent[b] = tracks_[t].id;
      }
      if (min_shared_ > 0 && shared >= min_shared_) {
        pairs.emplace_back(-shared, d, b, t);
        ++voxel_tracks[b];
        continue;
      }
      // Geometry where one side has no voxels to compare, or where the cluster holds some of
      // the track's (a part of an object whose cluster was cut differently): never for a
      // cluster of other voxels only.
      if (min_shared_ > 0 && shared == 0.0 && !tracks_[t].voxels.empty() &&
          !clusters[b].voxels.empty()) {
        continue;
      }
      const bool overlap = a.FootprintContains(k.center.x(), k.center.y()) ||
                           k.FootprintContains(a.center.x(), a.center.y());
      if (d <= max_distance_ || overlap) pairs.emplace_back(0.0, d, b, t);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::uint64_t> ids(clusters.size(), 0);
  std::vector<bool> track_used(tracks_.size(), false);
  std::vector<world::Box> before;  // the matched tracks' boxes before this frame
  std::vector<std::pair<std::size_t, std::size_t>> matched;  // (cluster, track)
  for (const auto& [share, d, b, t] : pairs) {
    if (ids[b] != 0 || track_used[t]) continue;
    ids[b] = tracks_[t].id;
    track_used[t] = true;
    before.push_back(tracks_[t].box);
    matched.emplace_back(b, t);
    tracks_[t].box = clusters[b].box;
    // A joined cluster's voxels would make the track a sample of both objects, which neither
    // part matches once they come apart: the track keeps its own.
    if (!clusters[b].voxels.empty() && voxel_tracks[b] <= 1) {
      tracks_[t].voxels = Sample(clusters[b].voxels, kVoxelSample);
    }
    ++tracks_[t].frames_seen;
  }
  // Tracks this frame did not continue whose voxels and box lie in another track's cluster:
  // parts of its object (a face cut into strips by a grazing view, a box split in two by one
  // view's cut) that the whole is seen as now (see the header for what keeps an object that
  // only joined a neighbour's cluster).
  merged_.clear();
  if (min_shared_ > 0) {
    for (std::size_t t = 0; t < tracks_.size(); ++t) {
      if (track_used[t] || tracks_[t].voxels.empty()) continue;
      for (std::size_t m = 0; m < matched.size(); ++m) {
        const auto [b, u] = matched[m];
        if (Shared(tracks_[t].voxels, clusters[b].voxels) < kMergeShared) continue;
        if (world::ShareInside(tracks_[t].box, clusters[b].box) < kMergeInside) continue;
        const bool cut = tracks_[t].parent == tracks_[u].id || tracks_[u].parent == tracks_[t].id;
        if (!cut && world::ShareInside(tracks_[t].box, before[m]) < kMergeInside) {
          continue;
        }
        merged_.push_back({tracks_[t].id, tracks_[u].id});
        break;
      }
    }
    std::erase_if(tracks_, [this](const Track& t) {
      return std::any_of(merged_.begin(), merged_.end(),
                         [&t](const Merge& m) { return m.part == t.id; });
    });
  }
  // New tracks in the order of their boxes' centres, not of the clusters: the clusters come in
  // the fused map's hash order, which a restored map does not share, and the ids must not
  // depend on it.
  std::vector<std::size_t> fresh;
  for (std::size_t b = 0; b < clusters.size(); ++b) {
    if (ids[b] == 0) fresh.push_back(b);
  }
  std::sort(fresh.begin(), fresh.end(), [&clusters](std::size_t a, std::size_t b) {
    const Eigen::Vector3d& p = clusters[a].box.center;
    const Eigen::Vector3d& q = clusters[b].box.center;
    return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z());
  });
  for (const std::size_t b : fresh) {
    ids[b] = next_id_++;
    tracks_.push_back(
        Track{ids[b], clusters[b].box, 1, Sample(clusters[b].voxels, kVoxelSample), parent[b]});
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

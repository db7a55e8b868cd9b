#include "perception/fusion.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "world/byte_codec.h"

namespace ferret::perception {

absl::Status FusionOptions::Validate() const {
  if (!(voxel_size > 0.0) || max_voxels == 0 || !(carve_margin >= 0.0)) {
    return absl::InvalidArgumentError(fmt::format(
        "FusionOptions: voxel_size = {} (> 0), max_voxels = {} (>= 1), carve_margin = {} (>= 0)",
        voxel_size, max_voxels, carve_margin));
  }
  return absl::OkStatus();
}

namespace {

// 21 bits per axis, offset so that +-5 km at 5 mm fits.
constexpr std::int64_t kCellOffset = 1 << 20;

std::int64_t CellKey(std::int64_t ix, std::int64_t iy, std::int64_t iz) {
  return ((ix + kCellOffset) << 42) | ((iy + kCellOffset) << 21) | (iz + kCellOffset);
}

}  // namespace

std::int64_t VoxelMap::Cell(double coordinate) const {
  return static_cast<std::int64_t>(std::floor(coordinate / options_.voxel_size));
}

std::int64_t VoxelMap::Key(const Eigen::Vector3d& p) const {
  return CellKey(Cell(p.x()), Cell(p.y()), Cell(p.z()));
}

std::size_t VoxelMap::Insert(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<std::uint32_t>& rgb) {
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::int64_t key = Key(points[i]);
    auto it = index_.find(key);
    if (it == index_.end()) {
      if (voxels_.size() >= options_.max_voxels) {
        saturated_ = true;
        ++dropped;
        continue;
      }
      it = index_.emplace(key, static_cast<std::uint32_t>(voxels_.size())).first;
      voxels_.emplace_back(key, Voxel{});
    }
    Voxel& v = voxels_[it->second].second;
    if (v.count >= 64) continue;  // enough samples: keeps the sums in float precision
    v.sx += static_cast<float>(points[i].x());
    v.sy += static_cast<float>(points[i].y());
    v.sz += static_cast<float>(points[i].z());
    ++v.count;
    if (!rgb.empty()) {
      v.r += (rgb[i] >> 16) & 0xFF;
      v.g += (rgb[i] >> 8) & 0xFF;
      v.b += rgb[i] & 0xFF;
    }
  }
  return dropped;
}

std::size_t VoxelMap::Carve(const world::Camera& camera, const PointCloud& cloud) {
  if (!cloud.organized()) return 0;
  const int w = static_cast<int>(cloud.width), h = static_cast<int>(cloud.height);
  return EraseWhere([&](const Eigen::Vector3d& p) {
    double u = 0, v = 0, depth = 0;
    if (!camera.Project(p, &u, &v, &depth)) return false;
    const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
    if (iu < 0 || iv < 0 || iu >= w || iv >= h) return false;
    const float measured = cloud.points[static_cast<std::size_t>(iv) * w + iu].z();
    return std::isfinite(measured) && measured > depth + options_.carve_margin;
  });
}

std::size_t VoxelMap::EraseInside(const world::Box& box, double margin) {
  const auto inside = [&](const Eigen::Vector3d& p) { return box.Contains(p, margin); };
  // A centroid inside lies in a cell of the box's axis-aligned bounds, widened by kSlack (a
  // voxel's centroid lies in its own cell but for the rounding of its float sums, ~1e-5 m, and
  // floor is monotonic): those cells are looked up one by one when they are fewer than the
  // voxels (an object's few thousand against a map's 10^5), every voxel is tested otherwise.
  // The same voxels go either way, and so the same order is left.
  const Eigen::Vector3d h = box.extents * 0.5 + Eigen::Vector3d::Constant(margin);
  const double c = std::abs(std::cos(box.yaw)), s = std::abs(std::sin(box.yaw));
  constexpr double kSlack = 1e-4;
  const Eigen::Vector3d reach(c * h.x() + s * h.y() + kSlack, s * h.x() + c * h.y() + kSlack,
                              h.z() + kSlack);
  const Eigen::Vector3d lo = box.center - reach, hi = box.center + reach;
  if (!lo.allFinite() || !hi.allFinite()) return EraseWhere(inside);
  std::int64_t first[3], last[3];
  double cells = 1.0;
  for (int a = 0; a < 3; ++a) {
    first[a] = Cell(lo[a]);
    last[a] = Cell(hi[a]);
    cells *= static_cast<double>(last[a] - first[a] + 1);
  }
  if (!(cells < static_cast<double>(voxels_.size()))) return EraseWhere(inside);
  std::vector<std::size_t> doomed;
  for (std::int64_t ix = first[0]; ix <= last[0]; ++ix) {
    for (std::int64_t iy = first[1]; iy <= last[1]; ++iy) {
      for (std::int64_t iz = first[2]; iz <= last[2]; ++iz) {
        const auto it = index_.find(CellKey(ix, iy, iz));
        if (it != index_.end() && inside(Centroid(voxels_[it->second].second))) {
          doomed.push_back(it->second);
        }
      }
    }
  }
  std::sort(doomed.begin(), doomed.end());
  EraseAt(doomed);
  return doomed.size();
}

void VoxelMap::EraseAt(const std::vector<std::size_t>& ascending) {
  for (std::size_t k = ascending.size(); k-- > 0;) {
    const std::size_t i = ascending[k];
    index_.erase(voxels_[i].first);
    if (i + 1 != voxels_.size()) {
      voxels_[i] = voxels_.back();
      index_[voxels_[i].first] = static_cast<std::uint32_t>(i);
    }
    voxels_.pop_back();
  }
  if (!ascending.empty()) saturated_ = voxels_.size() >= options_.max_voxels;
}

std::vector<Eigen::Vector3d> VoxelMap::Points() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(voxels_.size());
  for (const auto& [key, v] : voxels_) {
    out.push_back(Centroid(v));
  }
  return out;
}

std::vector<std::uint32_t> VoxelMap::Colours() const {
  std::vector<std::uint32_t> out;
  out.reserve(voxels_.size());
  for (const auto& [key, v] : voxels_) {
    const std::uint32_t c = v.count;
    out.push_back(((v.r / c) << 16) | ((v.g / c) << 8) | (v.b / c));
  }
  return out;
}

std::size_t VoxelMap::memory_bytes() const {
  // The voxels, and the index's slots with their control bytes.
  return voxels_.size() * sizeof(voxels_[0]) +
         index_.capacity() * (sizeof(std::pair<std::int64_t, std::uint32_t>) + 1);
}

std::string VoxelMap::Serialize() const {
  world::ByteWriter w;
  w.Reserve(SerializedSize());
  Serialize(w);
  return w.Take();
}

void VoxelMap::Serialize(world::ByteWriter& w) const {
  w.Put<std::uint64_t>(voxels_.size());
  w.Put<std::uint8_t>(saturated_ ? 1 : 0);
  for (const auto& [key, v] : voxels_) {
    w.Put(key);
    w.Put(v);
  }
}

std::uint64_t VoxelMap::SerializedSize() const {
  return sizeof(std::uint64_t) + sizeof(std::uint8_t) +
         voxels_.size() * (sizeof(std::int64_t) + sizeof(Voxel));
}

absl::Status VoxelMap::Deserialize(std::string_view bytes) {
  world::ByteReader r(bytes);
  std::uint64_t n = 0;
  std::uint8_t saturated = 0;
  if (!r.GetCount(&n, sizeof(std::int64_t) + sizeof(Voxel)) || !r.Get(&saturated)) {
    return absl::InvalidArgumentError("voxel map bytes are truncated");
  }
  if (n > options_.max_voxels) {
    return absl::InvalidArgumentError(fmt::format(
        "voxel map bytes hold {} voxels, more than max_voxels = {}", n, options_.max_voxels));
  }
  // In the order they were written: the order of the map that wrote them.
  std::deque<std::pair<std::int64_t, Voxel>> voxels(n);
  absl::flat_hash_map<std::int64_t, std::uint32_t> index;
  index.reserve(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    auto& [key, v] = voxels[i];
    if (!r.Get(&key) || !r.Get(&v) || v.count == 0) {
      return absl::InvalidArgumentError("voxel map bytes are truncated or damaged");
    }
    if (!index.emplace(key, static_cast<std::uint32_t>(i)).second) {
      return absl::InvalidArgumentError("voxel map bytes hold a voxel twice");
    }
  }
  if (!r.done()) return absl::InvalidArgumentError("voxel map bytes have trailing data");
  voxels_ = std::move(voxels);
  index_ = std::move(index);
  saturated_ = saturated != 0;
  return absl::OkStatus();
}

}  // namespace ferret::perception

#include "planner/object_search/grid_world.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace ferret::planner::object_search {

absl::Status GridWorldOptions::Validate() const {
  if (!(resolution > 0.0) || resolution > 1.0) {
    return absl::InvalidArgumentError(
        fmt::format("GridWorldOptions::resolution = {}, must be in (0, 1] m", resolution));
  }
  if (!(free_decrement >= 0.0) || !(object_decrement >= 0.0) || !(target_increment >= 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("GridWorldOptions increments = ({}, {}, {}), must be >= 0", free_decrement,
                    object_decrement, target_increment));
  }
  if (!(min_log_odds < 0.0) || !(max_log_odds > 0.0)) {
    return absl::InvalidArgumentError(
        fmt::format("GridWorldOptions::min_log_odds/max_log_odds = {}/{}, must be < 0 < max",
                    min_log_odds, max_log_odds));
  }
  return absl::OkStatus();
}

absl::Status GridWorld::CheckSize(const Workspace& workspace, const GridWorldOptions& options) {
  // In doubles: the cell counts of a large workspace at a fine resolution overflow an int.
  const Eigen::Vector2d span = (workspace.bounds_max - workspace.bounds_min).head<2>();
  const double cols = std::max(1.0, std::ceil(span.x() / options.resolution - 1e-9));
  const double rows = std::max(1.0, std::ceil(span.y() / options.resolution - 1e-9));
  if (rows * cols > static_cast<double>(kMaxCells)) {
    return absl::InvalidArgumentError(fmt::format(
        "grid world of {:.0f} x {:.0f} cells ({:.2f} x {:.2f} m at resolution {} m), at most {} "
        "cells: a coarser resolution or smaller workspace bounds",
        rows, cols, span.y(), span.x(), options.resolution, kMaxCells));
  }
  return absl::OkStatus();
}

GridWorld::GridWorld(const Workspace& workspace, const GridWorldOptions& options,
                     const Eigen::Vector3d& target_size)
    : workspace_(workspace), options_(options), target_size_(target_size) {
  origin_ = workspace.bounds_min.head<2>();
  const Eigen::Vector2d span = (workspace.bounds_max - workspace.bounds_min).head<2>();
  cols_ = std::max(1, static_cast<int>(std::ceil(span.x() / options.resolution - 1e-9)));
  rows_ = std::max(1, static_cast<int>(std::ceil(span.y() / options.resolution - 1e-9)));
  log_odds_.assign(static_cast<std::size_t>(rows_ * cols_), 0.0f);
  supports_.resize(log_odds_.size());
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const Eigen::Vector2d p = CellCenter(r, c);
      for (const Furniture& f : workspace.furniture) {
        if (!f.box.FootprintContains(p.x(), p.y())) continue;
        for (double h : f.SupportHeights()) {
          if (h + target_size.z() <= workspace.bounds_max.z() && h >= workspace.bounds_min.z()) {
            supports_[Index(r, c)].push_back(static_cast<float>(h));
          }
        }
      }
    }
  }
  for (const Furniture& f : workspace.furniture) {
    for (const Box& b : f.OccluderBoxes()) occluders_.emplace_back(b);
  }
  RebuildSampler();
}

bool GridWorld::CellOf(double x, double y, int* r, int* c) const {
  const int cc = static_cast<int>(std::floor((x - origin_.x()) / options_.resolution));
  const int rr = static_cast<int>(std::floor((y - origin_.y()) / options_.resolution));
  if (rr < 0 || cc < 0 || rr >= rows_ || cc >= cols_) return false;
  *r = rr;
  *c = cc;
  return true;
}

std::vector<float> GridWorld::Probabilities() const {
  std::vector<float> p(log_odds_.size(), 0.0f);
  double total = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (supports_[i].empty()) continue;
    const double v = 1.0 / (1.0 + std::exp(-static_cast<double>(log_odds_[i])));
    p[i] = static_cast<float>(v);
    total += v;
  }
  if (total > 0.0) {
    for (float& v : p) v = static_cast<float>(v / total);
  }
  return p;
}

double GridWorld::MassUnder(const std::vector<float>& probabilities, const Box& box) const {
  double mass = 0.0;
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const Eigen::Vector2d xy = CellCenter(r, c);
      if (box.FootprintContains(xy.x(), xy.y())) mass += probabilities[Index(r, c)];
    }
  }
  return mass;
}

void GridWorld::Update(const Camera& camera, const std::vector<GridObject>& objects) {
  const double half_height = target_size_.z() * 0.5;
  std::vector<PreparedBox> boxes;
  boxes.reserve(objects.size());
  for (const GridObject& o : objects) boxes.emplace_back(o.box);
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      const std::size_t i = Index(r, c);
      if (supports_[i].empty()) continue;
      const Eigen::Vector2d xy = CellCenter(r, c);
      // Which object, if any, covers the cell (the first visible one whose footprint holds it).
      std::size_t cover = kNone;
      for (std::size_t k = 0; k < objects.size(); ++k) {
        if (objects[k].visible && boxes[k].FootprintContains(xy.x(), xy.y())) {
          cover = k;
          break;
        }
      }
      bool any_seen = false, all_seen = true;
      for (float h : supports_[i]) {
        const bool seen = PointSeen(camera, {xy.x(), xy.y(), h + half_height}, boxes, cover);
        any_seen = any_seen || seen;
        all_seen = all_seen && seen;
      }
      float& lo = log_odds_[i];
      if (cover != kNone) {
        if (!any_seen) continue;
        lo += static_cast<float>(objects[cover].detected_target ? options_.target_increment
                                                                : -options_.object_decrement);
      } else if (all_seen) {
        lo -= static_cast<float>(options_.free_decrement);
      } else {
        continue;
      }
      lo = std::clamp(lo, static_cast<float>(options_.min_log_odds),
                      static_cast<float>(options_.max_log_odds));
    }
  }
  RebuildSampler();
}

bool GridWorld::PointSeen(const Camera& camera, const Eigen::Vector3d& p,
                          const std::vector<PreparedBox>& boxes, std::size_t skip) const {
  if (!camera.InFrustum(p)) return false;
  const Eigen::Vector3d from = camera.position();
  const Eigen::Vector3d d = p - from;
  const double dist = d.norm();
  const Eigen::Vector3d dir = d / dist;
  const double reach = dist - 1e-3;  // stop short of the point itself
  for (const PreparedBox& b : occluders_) {
    if (RayHitsBox(from, dir, reach, b)) return false;
  }
  for (std::size_t k = 0; k < boxes.size(); ++k) {
    if (k != skip && RayHitsBox(from, dir, reach, boxes[k])) return false;
  }
  return true;
}

void GridWorld::RebuildSampler() {
  cumulative_.clear();
  cumulative_cell_.clear();
  double total = 0.0;
  for (std::size_t i = 0; i < log_odds_.size(); ++i) {
    if (supports_[i].empty()) continue;
    total += 1.0 / (1.0 + std::exp(-static_cast<double>(log_odds_[i])));
    cumulative_.push_back(total);
    cumulative_cell_.push_back(static_cast<std::uint32_t>(i));
  }
}

Eigen::Vector3d GridWorld::SampleGuessCenter(Rng& rng, int* row, int* col) const {
  if (cumulative_.empty()) {
    // No support surface at all: the centre of the workspace.
    if (row != nullptr) *row = rows_ / 2;
    if (col != nullptr) *col = cols_ / 2;
    return (workspace_.bounds_min + workspace_.bounds_max) * 0.5;
  }
  const double u = rng.Uniform01() * cumulative_.back();
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()),
                                              cumulative_.size() - 1);
  const std::uint32_t cell = cumulative_cell_[k];
  const int r = static_cast<int>(cell) / cols_, c = static_cast<int>(cell) % cols_;
  if (row != nullptr) *row = r;
  if (col != nullptr) *col = c;
  const Eigen::Vector2d corner =
      origin_ + Eigen::Vector2d(c * options_.resolution, r * options_.resolution);
  const std::vector<float>& levels = supports_[cell];
  const float h = levels[rng.UniformInt(static_cast<std::uint32_t>(levels.size()))];
  return {corner.x() + rng.Uniform01() * options_.resolution,
          corner.y() + rng.Uniform01() * options_.resolution, h + target_size_.z() * 0.5};
}

absl::Status GridWorld::SetRawLogOdds(std::vector<float> values) {
  if (values.size() != log_odds_.size()) {
    return absl::InvalidArgumentError(
        fmt::format("grid world has {} cells, the snapshot {}", log_odds_.size(), values.size()));
  }
  log_odds_ = std::move(values);
  RebuildSampler();
  return absl::OkStatus();
}

}  // namespace ferret::planner::object_search

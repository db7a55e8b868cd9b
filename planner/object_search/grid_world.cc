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
  // A cell has at most one level cell per distinct support height, and GetBelief sends a
  // map of all cells per height: heights x cells bounds both.
  std::vector<double> heights;
  for (const Furniture& f : workspace.furniture) {
    const std::vector<double> hs = f.SupportHeights();
    heights.insert(heights.end(), hs.begin(), hs.end());
  }
  std::sort(heights.begin(), heights.end());
  heights.erase(
      std::unique(heights.begin(), heights.end(), [](double x, double y) { return y - x < 1e-3; }),
      heights.end());
  if (heights.size() > static_cast<std::size_t>(kMaxSupportHeights)) {
    return absl::InvalidArgumentError(
        fmt::format("the furniture has {} distinct support heights, at most {}", heights.size(),
                    kMaxSupportHeights));
  }
  const double level_cells = static_cast<double>(heights.size()) * rows * cols;
  if (level_cells > static_cast<double>(kMaxLevelCells)) {
    return absl::InvalidArgumentError(fmt::format(
        "{} support heights x {:.0f} grid cells = {:.0f} level cells, at most {}: fewer support "
        "heights, smaller workspace bounds or a coarser resolution",
        heights.size(), rows * cols, level_cells, kMaxLevelCells));
  }
  return absl::OkStatus();
}

bool GridWorld::StandsOn(const Box& box, double level) {
  const double bottom = box.center.z() - box.extents.z() * 0.5;
  const double top = box.center.z() + box.extents.z() * 0.5;
  return level >= bottom - kStandTolerance && level < top;
}

GridWorld::GridWorld(const Workspace& workspace, const GridWorldOptions& options,
                     const Eigen::Vector3d& target_size)
    : workspace_(workspace), options_(options), target_size_(target_size) {
  origin_ = workspace.bounds_min.head<2>();
  const Eigen::Vector2d span = (workspace.bounds_max - workspace.bounds_min).head<2>();
  cols_ = std::max(1, static_cast<int>(std::ceil(span.x() / options.resolution - 1e-9)));
  rows_ = std::max(1, static_cast<int>(std::ceil(span.y() / options.resolution - 1e-9)));
  first_.reserve(static_cast<std::size_t>(rows_ * cols_) + 1);
  std::vector<float> cell_levels;
  for (int r = 0; r < rows_; ++r) {
    for (int c = 0; c < cols_; ++c) {
      first_.push_back(static_cast<std::uint32_t>(heights_.size()));
      const Eigen::Vector2d p = CellCenter(r, c);
      cell_levels.clear();
      for (const Furniture& f : workspace.furniture) {
        if (!f.box.FootprintContains(p.x(), p.y())) continue;
        for (double h : f.SupportHeights()) {
          if (h + target_size.z() <= workspace.bounds_max.z() && h >= workspace.bounds_min.z()) {
            cell_levels.push_back(static_cast<float>(h));
          }
        }
      }
      // Bottom to top, one level cell per surface (two tables of the same height touching).
      std::sort(cell_levels.begin(), cell_levels.end());
      cell_levels.erase(std::unique(cell_levels.begin(), cell_levels.end(),
                                    [](float a, float b) { return b - a < 1e-3f; }),
                        cell_levels.end());
      for (float h : cell_levels) {
        heights_.push_back(h);
        cell_of_.push_back(static_cast<std::uint32_t>(Index(r, c)));
      }
    }
  }
  first_.push_back(static_cast<std::uint32_t>(heights_.size()));
  log_odds_.assign(heights_.size(), 0.0f);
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

void GridWorld::Locate(std::size_t i, int* r, int* c) const {
  *r = static_cast<int>(cell_of_[i]) / cols_;
  *c = static_cast<int>(cell_of_[i]) % cols_;
}

std::vector<float> GridWorld::Probabilities() const {
  std::vector<float> p(log_odds_.size(), 0.0f);
  double total = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double v = 1.0 / (1.0 + std::exp(-static_cast<double>(log_odds_[i])));
    p[i] = static_cast<float>(v);
    total += v;
  }
  if (total > 0.0) {
    for (float& v : p) v = static_cast<float>(v / total);
  }
  return p;
}

std::vector<float> GridWorld::CellProbabilities(const std::vector<float>& probabilities) const {
  std::vector<float> cells(static_cast<std::size_t>(rows_ * cols_), 0.0f);
  for (std::size_t i = 0; i < probabilities.size() && i < cell_of_.size(); ++i) {
    cells[cell_of_[i]] += probabilities[i];
  }
  return cells;
}

double GridWorld::MassUnder(const std::vector<float>& probabilities, const Box& box) const {
  double mass = 0.0;
  for (std::size_t i = 0; i < probabilities.size() && i < cell_of_.size(); ++i) {
    const int r = static_cast<int>(cell_of_[i]) / cols_, c = static_cast<int>(cell_of_[i]) % cols_;
    const Eigen::Vector2d xy = CellCenter(r, c);
    if (StandsOn(box, heights_[i]) && box.FootprintContains(xy.x(), xy.y())) {
      mass += probabilities[i];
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
      const std::size_t begin = first_[Index(r, c)], end = first_[Index(r, c) + 1];
      if (begin == end) continue;
      const Eigen::Vector2d xy = CellCenter(r, c);
      for (std::size_t i = begin; i < end; ++i) {
        const double h = heights_[i];
        // Which object, if any, covers this level cell: the first visible one standing on the
        // level whose footprint holds the cell's centre.
        std::size_t cover = kNone;
        for (std::size_t k = 0; k < objects.size(); ++k) {
          if (objects[k].visible && boxes[k].FootprintContains(xy.x(), xy.y()) &&
              StandsOn(objects[k].box, h)) {
            cover = k;
            break;
          }
        }
        if (!PointSeen(camera, {xy.x(), xy.y(), h + half_height}, boxes, cover)) continue;
        float& lo = log_odds_[i];
        if (cover == kNone) {
          lo -= static_cast<float>(options_.free_decrement);
        } else {
          lo += static_cast<float>(objects[cover].detected_target ? options_.target_increment
                                                                  : -options_.object_decrement);
        }
        lo = std::clamp(lo, static_cast<float>(options_.min_log_odds),
                        static_cast<float>(options_.max_log_odds));
      }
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
  cumulative_.resize(log_odds_.size());
  double total = 0.0;
  for (std::size_t i = 0; i < log_odds_.size(); ++i) {
    total += 1.0 / (1.0 + std::exp(-static_cast<double>(log_odds_[i])));
    cumulative_[i] = total;
  }
}

Eigen::Vector3d GridWorld::SampleGuessCenter(Rng& rng, std::size_t* level_cell) const {
  if (cumulative_.empty()) {
    // No support surface at all: the centre of the workspace.
    if (level_cell != nullptr) *level_cell = 0;
    return (workspace_.bounds_min + workspace_.bounds_max) * 0.5;
  }
  const double u = rng.Uniform01() * cumulative_.back();
  const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), u);
  const std::size_t i = std::min<std::size_t>(static_cast<std::size_t>(it - cumulative_.begin()),
                                              cumulative_.size() - 1);
  if (level_cell != nullptr) *level_cell = i;
  int r = 0, c = 0;
  Locate(i, &r, &c);
  const Eigen::Vector2d corner =
      origin_ + Eigen::Vector2d(c * options_.resolution, r * options_.resolution);
  return {corner.x() + rng.Uniform01() * options_.resolution,
          corner.y() + rng.Uniform01() * options_.resolution, heights_[i] + target_size_.z() * 0.5};
}

absl::Status GridWorld::SetRawLogOdds(std::vector<float> values) {
  if (values.size() != log_odds_.size()) {
    return absl::InvalidArgumentError(fmt::format("grid world has {} level cells, the snapshot {}",
                                                  log_odds_.size(), values.size()));
  }
  log_odds_ = std::move(values);
  RebuildSampler();
  return absl::OkStatus();
}

absl::Status GridWorld::SetCellLogOdds(const std::vector<float>& values) {
  if (values.size() != static_cast<std::size_t>(rows_ * cols_)) {
    return absl::InvalidArgumentError(
        fmt::format("grid world has {} cells, the snapshot {}", rows_ * cols_, values.size()));
  }
  for (std::size_t i = 0; i < log_odds_.size(); ++i) log_odds_[i] = values[cell_of_[i]];
  RebuildSampler();
  return absl::OkStatus();
}

}  // namespace ferret::planner::object_search

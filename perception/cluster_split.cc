#include "perception/cluster_split.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numbers>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "perception/euclidean_components.h"

namespace ferret::perception {

absl::Status SplitOptions::Validate() const {
  if (!(min_width >= 0) || !(tolerance >= 0) || !(cell > 0) || !(min_fill > 0 && min_fill <= 1) ||
      !(min_part_side >= 0) || min_part_points < 1 || !(height_step >= 0) ||
      !(min_part_width >= 0) || !(min_cover > 0 && min_cover <= 1)) {
    return absl::InvalidArgumentError(fmt::format(
        "SplitOptions: min_width = {} (>= 0), tolerance = {} (>= 0), cell = {} (> 0), min_fill "
        "= {} (in (0, 1]), min_part_side = {} (>= 0), min_part_points = {} (>= 1), height_step "
        "= {} (>= 0), min_part_width = {} (>= 0), min_cover = {} (in (0, 1])",
        min_width, tolerance, cell, min_fill, min_part_side, min_part_points, height_step,
        min_part_width, min_cover));
  }
  return absl::OkStatus();
}

namespace {

using Parts = std::vector<std::vector<int>>;

// The minimum-area rectangle of the members' footprint.
cv::RotatedRect Footprint(const std::vector<Eigen::Vector3d>& points,
                          const std::vector<int>& members) {
  std::vector<cv::Point2f> xy;
  xy.reserve(members.size());
  for (int i : members) {
    const Eigen::Vector3d& p = points[static_cast<std::size_t>(i)];
    xy.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  }
  return cv::minAreaRect(xy);
}

bool Narrow(const cv::RotatedRect& r, double min_width) {
  return std::min(r.size.width, r.size.height) < min_width;
}

bool Small(const cv::RotatedRect& r, double min_width) {
  return std::max(r.size.width, r.size.height) < min_width;
}

// Which parts of a cue are fragments rather than objects.
enum class Fragments {
  // Too few points, or a line: fewer than two of the footprint's sides and the height reach
  // min_part_width (the far rim of a lid; a face seen alone is a line from above but stands
  // up, and stays).
  kSmallOrLines,
  // Also any part thinner than min_part_width across its footprint: where the tops of a
  // surface's cells step, a strip that narrow is a surface seen edge-on (the silhouette of a
  // cylinder, whose points there lie below its rim), not an object standing beside another.
  kSmallOrThin,
};

bool IsFragment(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& part,
                const SplitOptions& options, Fragments kind) {
  if (static_cast<int>(part.size()) < options.min_part_points) return true;
  if (!(options.min_part_width > 0)) return false;
  const cv::RotatedRect r = Footprint(points, part);
  const double narrow = std::min(r.size.width, r.size.height);
  const double wide = std::max(r.size.width, r.size.height);
  if (kind == Fragments::kSmallOrThin && narrow < options.min_part_width) return true;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int i : part) {
    lo = std::min(lo, points[static_cast<std::size_t>(i)].z());
    hi = std::max(hi, points[static_cast<std::size_t>(i)].z());
  }
  const int sides = (narrow >= options.min_part_width ? 1 : 0) +
                    (wide >= options.min_part_width ? 1 : 0) +
                    (hi - lo >= options.min_part_width ? 1 : 0);
  return sides < 2;
}

// Fragments (above) join the large part nearest to their centroid among those that reach as
// high as the fragment (within height_step): a strip of a tall box's side seen above a cup
// beside it is the box's, however near the cup's rim it comes. With fewer than two large parts
// nothing is split.
Parts AbsorbFragments(const std::vector<Eigen::Vector3d>& points, Parts parts,
                      const SplitOptions& options, Fragments kind) {
  Parts large, small;
  for (auto& p : parts) {
    (IsFragment(points, p, options, kind) ? small : large).push_back(std::move(p));
  }
  if (large.size() < 2) {
    std::vector<int> all;
    for (const auto& p : large) all.insert(all.end(), p.begin(), p.end());
    for (const auto& p : small) all.insert(all.end(), p.begin(), p.end());
    return {std::move(all)};
  }
  // The large parts' points, thinned to at most kProbes in all, stand for them: a noisy
  // cluster may leave thousands of fragments, and each is compared with these only.
  constexpr std::size_t kProbes = 4096;
  std::size_t total = 0;
  for (const auto& p : large) total += p.size();
  const std::size_t stride = total / kProbes + 1;
  std::vector<std::pair<Eigen::Vector3d, std::size_t>> probes;
  for (std::size_t k = 0; k < large.size(); ++k) {
    for (std::size_t i = 0; i < large[k].size(); i += stride) {
      probes.emplace_back(points[static_cast<std::size_t>(large[k][i])], k);
    }
  }
  auto top = [&](const std::vector<int>& part) {
    double z = -std::numeric_limits<double>::infinity();
    for (int i : part) z = std::max(z, points[static_cast<std::size_t>(i)].z());
    return z;
  };
  std::vector<double> tops;
  tops.reserve(large.size());
  for (const auto& p : large) tops.push_back(top(p));
  const double highest = *std::max_element(tops.begin(), tops.end());
  for (const auto& fragment : small) {
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int i : fragment) centroid += points[static_cast<std::size_t>(i)];
    centroid /= static_cast<double>(fragment.size());
    // A fragment above every part goes to the nearest of all.
    const double reach = std::min(top(fragment), highest) - options.height_step;
    std::size_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (const auto& [p, k] : probes) {
      if (options.height_step > 0 && tops[k] < reach) continue;
      const double d = (p - centroid).squaredNorm();
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    large[best].insert(large[best].end(), fragment.begin(), fragment.end());
  }
  return large;
}

struct Rect {
  int x = 0, y = 0, w = 0, h = 0;
};

// The largest rectangle of cells where `free` holds (nx x ny, row-major by y), by the
// histogram-and-stack method, O(nx ny).
Rect LargestRectangle(const std::vector<char>& free, int nx, int ny) {
  Rect best;
  std::vector<int> height(static_cast<std::size_t>(nx), 0);
  std::vector<int> stack;
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      height[static_cast<std::size_t>(x)] =
          free[static_cast<std::size_t>(y) * nx + x] ? height[static_cast<std::size_t>(x)] + 1 : 0;
    }
    stack.clear();
    for (int x = 0; x <= nx; ++x) {
      const int hx = x < nx ? height[static_cast<std::size_t>(x)] : 0;
      while (!stack.empty() && height[static_cast<std::size_t>(stack.back())] >= hx) {
        const int top = stack.back();
        stack.pop_back();
        const int h = height[static_cast<std::size_t>(top)];
        const int left = stack.empty() ? 0 : stack.back() + 1;
        const int w = x - left;
        if (h * w > best.w * best.h) best = {left, y - h + 1, w, h};
      }
      stack.push_back(x);
    }
  }
  return best;
}

// Cue 2 of the file comment on one part: cells whose tops differ by more than height_step
// from every neighbour's belong to different objects.
// `footprint` is Footprint(points, members).
Parts SplitByHeight(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& members,
                    const cv::RotatedRect& footprint, const SplitOptions& options) {
  if (!(options.height_step > 0) || Small(footprint, options.min_width)) return {members};
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  for (int i : members) {
    lo = lo.cwiseMin(points[static_cast<std::size_t>(i)].head<2>());
    hi = hi.cwiseMax(points[static_cast<std::size_t>(i)].head<2>());
  }
  const int nx = static_cast<int>((hi.x() - lo.x()) / options.cell) + 1;
  const int ny = static_cast<int>((hi.y() - lo.y()) / options.cell) + 1;
  if (static_cast<long>(nx) * ny > 250000) return {members};
  auto cell_of = [&](int i) {
    const Eigen::Vector3d& p = points[static_cast<std::size_t>(i)];
    const int x = static_cast<int>((p.x() - lo.x()) / options.cell);
    const int y = static_cast<int>((p.y() - lo.y()) / options.cell);
    return static_cast<std::size_t>(y) * nx + x;
  };
  std::vector<double> top(static_cast<std::size_t>(nx) * ny,
                          -std::numeric_limits<double>::infinity());
  for (int i : members) {
    top[cell_of(i)] = std::max(top[cell_of(i)], points[static_cast<std::size_t>(i)].z());
  }
  std::vector<int> region(top.size(), -1);
  int regions = 0;
  std::vector<int> queue;
  for (int start = 0; start < nx * ny; ++start) {
    if (!std::isfinite(top[static_cast<std::size_t>(start)]) ||
        region[static_cast<std::size_t>(start)] >= 0) {
      continue;
    }
    region[static_cast<std::size_t>(start)] = regions;
    queue.assign(1, start);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int k = queue[q], x = k % nx, y = k / nx;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx < 0 || qy < 0 || qx >= nx || qy >= ny) continue;
          const auto n = static_cast<std::size_t>(qy) * nx + qx;
          if (region[n] >= 0 || !std::isfinite(top[n]) ||
              std::abs(top[n] - top[static_cast<std::size_t>(k)]) > options.height_step) {
            continue;
          }
          region[n] = regions;
          queue.push_back(static_cast<int>(n));
        }
      }
    }
    ++regions;
  }
  if (regions < 2) return {members};
  Parts parts(static_cast<std::size_t>(regions));
  for (int i : members) parts[static_cast<std::size_t>(region[cell_of(i)])].push_back(i);
  return AbsorbFragments(points, std::move(parts), options, Fragments::kSmallOrThin);
}

// Cue 3 of the file comment on one part.
Parts SplitByShape(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& members,
                   const SplitOptions& options) {
  const cv::RotatedRect r = Footprint(points, members);
  if (options.min_part_side <= 0 || Narrow(r, options.min_width)) return {members};
  const double yaw = r.angle * std::numbers::pi / 180.0;
  const double c = std::cos(yaw), s = std::sin(yaw);
  std::vector<Eigen::Vector2d> local;
  local.reserve(members.size());
  Eigen::Vector2d lo(1e18, 1e18);
  for (int i : members) {
    const Eigen::Vector3d& p = points[static_cast<std::size_t>(i)];
    const double dx = p.x() - r.center.x, dy = p.y() - r.center.y;
    local.emplace_back(c * dx + s * dy, -s * dx + c * dy);
    lo = lo.cwiseMin(local.back());
  }
  Eigen::Vector2i hi_cell(0, 0);
  std::vector<Eigen::Vector2i> cells;
  cells.reserve(local.size());
  for (const Eigen::Vector2d& q : local) {
    const Eigen::Vector2i cell(static_cast<int>((q.x() - lo.x()) / options.cell),
                               static_cast<int>((q.y() - lo.y()) / options.cell));
    cells.push_back(cell);
    hi_cell = hi_cell.cwiseMax(cell);
  }
  const int nx = hi_cell.x() + 1, ny = hi_cell.y() + 1;
  const int side = std::max(1, static_cast<int>(std::lround(options.min_part_side / options.cell)));
  // A grid this size belongs to a cluster far beyond an object's size: left as it is.
  if (static_cast<long>(nx) * ny > 250000 || (nx < 2 * side && ny < 2 * side)) return {members};
  std::vector<char> occupied(static_cast<std::size_t>(nx) * ny, 0);
  for (const Eigen::Vector2i& cell : cells) {
    occupied[static_cast<std::size_t>(cell.y()) * nx + cell.x()] = 1;
  }
  const auto filled = std::count(occupied.begin(), occupied.end(), 1);
  const bool fills = static_cast<double>(filled) >= options.min_fill * nx * ny;
  if (fills) {
    if (!(options.min_cover < 1)) return {members};
    // Only a footprint with a notch an object's side fits in (a U's inside) is cut.
    std::vector<char> empty(occupied.size());
    for (std::size_t k = 0; k < empty.size(); ++k) empty[k] = occupied[k] == 0 ? 1 : 0;
    const Rect notch = LargestRectangle(empty, nx, ny);
    if (std::min(notch.w, notch.h) < side) return {members};
  }

  // Rectangles, the largest first.
  std::vector<int> label(occupied.size(), -1);
  std::vector<char> free = occupied;
  int rectangles = 0;
  bool stubby = false;
  constexpr int kMaxParts = 16;
  while (rectangles < kMaxParts) {
    const Rect rect = LargestRectangle(free, nx, ny);
    if (std::min(rect.w, rect.h) < side) break;
    // The walls of a U are long; a cut of a full footprint into squares of the smallest side
    // is a cut across objects.
    stubby = stubby || std::max(rect.w, rect.h) < 2 * side;
    for (int y = rect.y; y < rect.y + rect.h; ++y) {
      for (int x = rect.x; x < rect.x + rect.w; ++x) {
        const std::size_t k = static_cast<std::size_t>(y) * nx + x;
        label[k] = rectangles;
        free[k] = 0;
      }
    }
    ++rectangles;
  }
  if (rectangles < 2) return {members};
  if (fills) {
    if (stubby) return {members};
    const auto covered = std::count_if(label.begin(), label.end(), [](int l) { return l >= 0; });
    if (static_cast<double>(covered) < options.min_cover * static_cast<double>(filled)) {
      return {members};
    }
  }
  // Every other cell takes the label of the nearest rectangle (breadth first, 4-neighbours).
  std::deque<int> queue;
  for (int k = 0; k < nx * ny; ++k) {
    if (label[static_cast<std::size_t>(k)] >= 0) queue.push_back(k);
  }
  while (!queue.empty()) {
    const int k = queue.front();
    queue.pop_front();
    const int x = k % nx, y = k / nx;
    const std::pair<int, int> next[] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
    for (const auto& [qx, qy] : next) {
      if (qx < 0 || qy < 0 || qx >= nx || qy >= ny) continue;
      const std::size_t q = static_cast<std::size_t>(qy) * nx + qx;
      if (label[q] >= 0) continue;
      label[q] = label[static_cast<std::size_t>(k)];
      queue.push_back(static_cast<int>(q));
    }
  }
  Parts parts(static_cast<std::size_t>(rectangles));
  for (std::size_t m = 0; m < members.size(); ++m) {
    const Eigen::Vector2i& cell = cells[m];
    parts[static_cast<std::size_t>(label[static_cast<std::size_t>(cell.y()) * nx + cell.x()])]
        .push_back(members[m]);
  }
  return AbsorbFragments(points, std::move(parts), options, Fragments::kSmallOrLines);
}

}  // namespace

std::vector<std::vector<int>> SplitTouching(const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<int>& members,
                                            const SplitOptions& options) {
  const cv::RotatedRect footprint = Footprint(points, members);
  if (members.size() < 2 * static_cast<std::size_t>(options.min_part_points) ||
      Small(footprint, options.min_width)) {
    return {members};
  }
  Parts out;
  if (Narrow(footprint, options.min_width)) {
    // The height cue alone (SplitOptions::min_width); its parts are as narrow.
    out = SplitByHeight(points, members, footprint, options);
  } else {
    Parts by_gaps = {members};
    if (options.tolerance > 0) {
      by_gaps = AbsorbFragments(points, EuclideanComponents(points, members, options.tolerance),
                                options, Fragments::kSmallOrLines);
    }
    for (const auto& part : by_gaps) {
      const cv::RotatedRect part_footprint =
          by_gaps.size() == 1 ? footprint : Footprint(points, part);
      for (const auto& level : SplitByHeight(points, part, part_footprint, options)) {
        for (auto& p : SplitByShape(points, level, options)) out.push_back(std::move(p));
      }
    }
  }
  for (auto& p : out) std::sort(p.begin(), p.end());
  std::sort(out.begin(), out.end(),
            [](const std::vector<int>& a, const std::vector<int>& b) { return a[0] < b[0]; });
  return out;
}

}  // namespace ferret::perception

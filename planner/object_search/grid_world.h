// GridWorld: where the target may be, as a layered 2.5D grid of log-odds over the workspace
// footprint (GPOMCP.md section 4; appendix A and H). Each (cell, support level) pair, a "level
// cell", holds the log-odds that the target stands there; a cell has one level per surface
// above it (a table top, each shelf board) and none over the floor. After each REAL
// observation, each level cell updates from its own test point (the level's height plus half
// the expected target height, over the cell's centre):
// - in view, not occluded, where no object was detected: decreases by `free_decrement`;
// - in view and covered by a detected non-target object standing on that level: decreases by
//   `object_decrement`;
// - in view and covered by the detected target standing on that level: increases by
//   `target_increment`;
// - out of view or occluded: unchanged.
// An object covers a level cell when its footprint holds the cell's centre and it stands on
// that level (StandsOn). The normalised level-cell probabilities (sigmoid of the log-odds,
// normalised over all level cells) are the distribution the guessed target object is sampled
// from, one centre per particle at each planning step: a level seen empty from a view loses
// its share, whatever the levels above or below it showed.
//
// A test point is "in view" when it projects into the image within range and the ray to it is
// blocked by no furniture and no known object (except the one covering it).
//
// Thread-safety: const methods may be called concurrently; Update is not.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "planner/object_search/world_types.h"

namespace ferret::planner::object_search {

struct GridWorldOptions {
  double resolution = 0.02;     // metres; must be below the target's smallest x/y size
  double free_decrement = 0.4;  // log-odds
  double object_decrement = 0.4;
  double target_increment = 0.85;
  double min_log_odds = -8.0;  // clamps, so that evidence can still be overturned
  double max_log_odds = 8.0;

  absl::Status Validate() const;
};

// One object as the grid world update sees it.
struct GridObject {
  Box box;
  bool detected_target = false;  // the detector called it the target in this observation
  bool visible = false;          // at least one octant was visible in this observation
};

class GridWorld {
 public:
  // The most cells a grid may have (20 x 20 m at 2 cm): a cell costs ~30 bytes in memory, and
  // GetBelief sends 4 bytes per cell.
  static constexpr std::int64_t kMaxCells = 1'000'000;
  // The most distinct support heights a workspace may have, and heights x cells (level cells
  // cost ~20 bytes in memory, and GetBelief sends a map of 4 bytes per cell per height).
  static constexpr int kMaxSupportHeights = 16;
  static constexpr std::int64_t kMaxLevelCells = 4'000'000;
  // An object stands on a level when the level lies at most this far below its box's bottom
  // (perceived boxes float a little above their support) and below its top.
  static constexpr double kStandTolerance = 0.1;

  // OK when the grid of `workspace` at `options.resolution` has at most kMaxCells cells, at
  // most kMaxSupportHeights distinct support heights, and distinct heights x cells (a bound
  // on the level cells, and what GetBelief's per-level maps hold) at most kMaxLevelCells;
  // INVALID_ARGUMENT naming the size otherwise. Precondition: both validate.
  static absl::Status CheckSize(const Workspace& workspace, const GridWorldOptions& options);

  // Whether an object in `box` stands on the surface at map height `level`.
  static bool StandsOn(const Box& box, double level);

  // Precondition: options.Validate() and workspace.Validate() are OK, and CheckSize.
  GridWorld(const Workspace& workspace, const GridWorldOptions& options,
            const Eigen::Vector3d& target_size);

  int rows() const { return rows_; }  // along y
  int cols() const { return cols_; }  // along x
  double resolution() const { return options_.resolution; }
  Eigen::Vector2d origin() const { return origin_; }  // map (x, y) of cell (0, 0)'s corner
  // Map (x, y) of the centre of cell (r, c).
  Eigen::Vector2d CellCenter(int r, int c) const {
    return origin_ +
           Eigen::Vector2d((c + 0.5) * options_.resolution, (r + 0.5) * options_.resolution);
  }
  bool CellOf(double x, double y, int* r, int* c) const;

  // Level cells are numbered cell by cell (row-major), each cell's levels bottom to top.
  std::size_t num_level_cells() const { return heights_.size(); }
  // How many support levels cell (r, c) has (0: the target cannot stand there).
  int levels(int r, int c) const {
    return static_cast<int>(first_[Index(r, c) + 1] - first_[Index(r, c)]);
  }
  bool supported(int r, int c) const { return levels(r, c) > 0; }
  // The index of level cell (r, c, level); precondition: level < levels(r, c).
  std::size_t LevelCell(int r, int c, int level) const {
    return first_[Index(r, c)] + static_cast<std::size_t>(level);
  }
  // The cell and the support height (map z) of level cell `i`.
  void Locate(std::size_t i, int* r, int* c) const;
  float height(std::size_t i) const { return heights_[i]; }
  float log_odds(std::size_t i) const { return log_odds_[i]; }

  // Normalised probabilities over level cells (sums to 1 when any cell is supported).
  std::vector<float> Probabilities() const;
  // The same summed over each cell's levels, row-major over rows x cols (for the wire's map).
  std::vector<float> CellProbabilities(const std::vector<float>& probabilities) const;
  // The share of `probabilities` (as Probabilities() returned) on level cells under `box`
  // that it stands on: the chance that the target stands there.
  double MassUnder(const std::vector<float>& probabilities, const Box& box) const;

  // Applies one real observation from `camera`: `objects` are all known, non-removed objects
  // (they occlude), with what this observation said about them.
  void Update(const Camera& camera, const std::vector<GridObject>& objects);

  // A centre for the guessed target: a level cell drawn by probability, a uniform point inside
  // its cell, at its height plus half the target height. Returns the level cell too.
  Eigen::Vector3d SampleGuessCenter(Rng& rng, std::size_t* level_cell = nullptr) const;
  // Rebuilds the sampling table after Update (called by Update; public for restored grids).
  void RebuildSampler();

  // For snapshots: one value per level cell.
  const std::vector<float>& raw_log_odds() const { return log_odds_; }
  absl::Status SetRawLogOdds(std::vector<float> values);
  // Snapshots written before the grid had levels hold one value per cell: every level of a
  // cell takes its cell's value.
  absl::Status SetCellLogOdds(const std::vector<float>& values);

 private:
  std::size_t Index(int r, int c) const { return static_cast<std::size_t>(r * cols_ + c); }
  // Whether `p` is in view and no occluder or object box other than boxes[skip] hides it.
  bool PointSeen(const Camera& camera, const Eigen::Vector3d& p,
                 const std::vector<PreparedBox>& boxes, std::size_t skip) const;

  const Workspace& workspace_;
  GridWorldOptions options_;
  Eigen::Vector3d target_size_;
  Eigen::Vector2d origin_;
  int rows_ = 0, cols_ = 0;
  std::vector<std::uint32_t> first_;    // per cell + 1: its first level cell (CSR offsets)
  std::vector<float> heights_;          // per level cell: the support height (map z)
  std::vector<std::uint32_t> cell_of_;  // per level cell: its cell's row-major index
  std::vector<float> log_odds_;         // per level cell
  std::vector<PreparedBox> occluders_;  // furniture, as Furniture::OccluderBoxes
  std::vector<double> cumulative_;      // sampling table over level cells
};

}  // namespace ferret::planner::object_search

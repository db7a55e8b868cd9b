// GridWorld: where the target may be, as a 2D grid of log-odds over the workspace footprint
// (GPOMCP.md section 4; appendix A and H). Each cell holds the log-odds that the target's
// footprint covers it. After each REAL observation:
// - a cell in view, not occluded, where no object was detected: decreases by `free_decrement`;
// - a cell in view covered by a detected non-target object: decreases by `object_decrement`;
// - a cell in view covered by the detected target: increases by `target_increment`;
// - a cell out of view or occluded: unchanged.
// The normalised cell probabilities (sigmoid of the log-odds, normalised over cells outside
// the furniture that holds nothing) are the distribution the guessed target object is sampled
// from, one centre per particle at each planning step.
//
// A cell is "in view" when the target, standing on a support surface over that cell, would be
// seen: its test point (support height + half the expected target height) projects into the
// image within range and the ray to it is blocked by no furniture and no known object. With
// several support levels over a cell (a shelf), the cell decreases only when every level is
// seen free; the target could still be on an unseen level.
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

  // OK when the grid of `workspace` at `options.resolution` has at most kMaxCells cells;
  // INVALID_ARGUMENT naming its size otherwise. Precondition: both validate.
  static absl::Status CheckSize(const Workspace& workspace, const GridWorldOptions& options);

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

  float log_odds(int r, int c) const { return log_odds_[Index(r, c)]; }
  // Whether a target could stand on cell (r, c): some support surface lies below it.
  bool supported(int r, int c) const { return !supports_[Index(r, c)].empty(); }
  // Normalised probabilities over supported cells (sums to 1), row-major.
  std::vector<float> Probabilities() const;
  // The share of `probabilities` (as Probabilities() returned) on cells whose centre lies in
  // the footprint of `box`: the chance that the target stands there.
  double MassUnder(const std::vector<float>& probabilities, const Box& box) const;

  // Applies one real observation from `camera`: `objects` are all known, non-removed objects
  // (they occlude), with what this observation said about them.
  void Update(const Camera& camera, const std::vector<GridObject>& objects);

  // A centre for the guessed target: a supported cell drawn by probability, a uniform point
  // inside it, at the support height plus half the target height. Returns the cell too.
  Eigen::Vector3d SampleGuessCenter(Rng& rng, int* row = nullptr, int* col = nullptr) const;
  // Rebuilds the sampling table after Update (called by Update; public for restored grids).
  void RebuildSampler();

  // For snapshots.
  const std::vector<float>& raw_log_odds() const { return log_odds_; }
  absl::Status SetRawLogOdds(std::vector<float> values);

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
  std::vector<float> log_odds_;
  std::vector<std::vector<float>> supports_;  // per cell: support heights (map z)
  std::vector<PreparedBox> occluders_;        // furniture, as Furniture::OccluderBoxes
  std::vector<double> cumulative_;            // sampling table over supported cells
  std::vector<std::uint32_t> cumulative_cell_;
};

}  // namespace ferret::planner::object_search

// Knobs of the object-search POMDP (GPOMCP.md sections 2-3), with the paper's defaults where it
// has them (appendix I) and documented choices where it does not.
#pragma once

#include <Eigen/Core>

#include "absl/status/status.h"

namespace ferret::planner::object_search {

struct ModelOptions {
  double detection_true_positive = 0.9;   // p_tp: the detector fires on the visible target
  double detection_false_positive = 0.1;  // p_fp: ... on a visible non-target
  // In [1, 8]: a view tells the detector's verdict on an object only when at least this many
  // of its octants are visible; a view of fewer shows where it is and what it hides, and
  // neither a detection nor a miss is drawn or counted (its log-odds and its posterior stay).
  // 1 (the paper's model): every view with a visible octant. A real detector misses a partly
  // hidden target far more often than p_tp says (ferret-perfbench's hit rate by visible
  // fraction: 0.99 above 3/4 of the target, 0.7 from 1/2 to 3/4, at most 0.5 below), so
  // counting those views as misses rules the target out and lets the robot take it away.
  int detection_min_octants = 1;
  // >= 0: the detector fires less on an object that looks small. A view of an object whose
  // box covers P pixels (Camera::ProjectedPixels, occluders ignored) fires with f * p_tp on
  // the target and f * p_fp on the others, f = min(1, P / detection_full_pixels): a hit is as
  // telling as ever (f cancels in p_tp / p_fp), a miss tells less the smaller the object looks
  // (its log-likelihood ratio log((1 - f p_tp) / (1 - f p_fp)) goes to 0 with f, and its
  // log-odds step is l_miss times that ratio over the ratio at f = 1). 0 (the paper's model):
  // f = 1 for every view. A real detector misses a target of a few hundred pixels in many
  // views (ferret-perfbench's detection by visible pixels); counted at full weight, those
  // misses rule it out and let the robot take it away.
  double detection_full_pixels = 0.0;
  double log_odds_hit = 1.0;        // l_hit: a visible octant's log-odds after "target detected"
  double log_odds_miss = 1.0;       // l_miss: ... decrease after "not the target"
  int n_odds = 2;                   // octants averaged by the declare/remove tests (appendix I)
  double declare_threshold = 2.0;   // C_t > 0: declare when mean of the n_odds smallest >= C_t
  double remove_threshold = -2.0;   // C_d < 0: remove when mean of the n_odds largest <= C_d
  double reward_step = -20.0;       // R_min, every step (any of -1..-20 behaves alike)
  double reward_declare = 10000.0;  // +R_max for the true target, -R_max for a wrong one
  double reward_failed_remove = -100.0;  // extra cost of a removal that fails
  // In (0, 1]: each real removal of an object that failed multiplies the move-ability the
  // session believes of it (perception's r_move, or the world's) by this, so a robot that
  // keeps failing on an object (stuck, too heavy, or nothing graspable where perception put
  // a box) stops trying it; 1 learns nothing from failures. r_move is often reported as 1,
  // which no Bayesian update with a fixed failure chance could lower.
  double failed_removal_discount = 0.5;
  double discount = 0.95;
  // Whether the guessed target object exists (GPOMCP, POMCP_f). Without it (plain POMCP) a
  // particle whose target is not among the detected objects has no object standing for it:
  // nothing to see, occlude or declare.
  bool use_guess = true;
  // Whether an object's own box hides its octants whose outer faces all turn away from the
  // camera. Off (the default) is GPOMCP.md's visibility: only other boxes and furniture hide
  // an octant, so one clear view shows all eight and n_odds matters only among occluders.
  bool self_occlusion = false;
  // Size of the guessed target object (expected target extents, metres).
  Eigen::Vector3d target_size{0.08, 0.08, 0.12};

  absl::Status Validate() const;
};

}  // namespace ferret::planner::object_search

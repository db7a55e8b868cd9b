// Touching objects: Euclidean clustering joins objects whose surfaces come closer than its
// tolerance (a box pushed against a row of others, a cup standing in a nook of boxes), and the
// joined cluster is wider than any gripper opens, so the planner sees one object it can never
// pick up. SplitTouching cuts such a cluster apart with three cues, each only where it applies:
//  1. gaps: the cluster's points are clustered again at a tolerance just above the fused map's
//     voxel size, so that a gap of a voxel or two separates; fragments too small to be an
//     object (sparse or noisy surface, a lid's rim seen as a line) go back to the nearest
//     part;
//  2. height: on a grid of `cell` seen from above, each cell's top (its highest point); cells
//     joined where neighbouring tops differ by at most `height_step` are one object, so a cup
//     standing between two taller boxes comes apart from them even where no gap shows; a
//     slope (a bowl's inside, a cylinder's rim) changes little from cell to cell and stays,
//     and a strip narrower than `min_part_width` (the silhouette of a cylinder, seen below its
//     rim) is a fragment;
//  3. shape: a part whose footprint, seen from above on a grid of `cell`, fills less than
//     `min_fill` of its minimum-area rectangle (a U of three boxes, an L of two) is cut into
//     rectangles, the largest filled one first, each at least `min_part_side` on both sides;
//     what is left over goes to the nearest rectangle. A footprint that fills its rectangle
//     is cut too when a notch of `min_part_side` on both sides is missing from it and such
//     rectangles, at least two and each at least twice that long, cover `min_cover` of it:
//     a U of boxes whose walls the fused
//     map made thicker than they are (mixed depth at their edges), so that its inside is
//     small. A disk has no such notch unless it is large, and its largest rectangles cover far
//     less (2/pi for the first); a box seen whole is one rectangle.
// A single object keeps its cluster: a box or a cylinder seen from above fills its rectangle,
// one seen from the side only is a thin line, and two faces of one box seen from a corner form
// an L of lines no rectangle of `min_part_side` fits in.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"

namespace ferret::perception {

struct SplitOptions {
  // Metres. Clusters smaller than this on both sides of their footprint are left alone: one
  // object a gripper takes as it is. One narrower than this on one side only is cut by the
  // height cue alone (a cup standing against a wall, too close for a gap to show; two boxes
  // of one height side by side stay one, as a gripper can take them). 0 checks every cluster.
  double min_width = 0.09;
  double tolerance = 0.007;      // metres: the re-clustering tolerance (cue 1); 0 turns it off
  double cell = 0.01;            // metres: the footprint grid (cues 2 and 3)
  double height_step = 0.03;     // metres between neighbouring cells' tops (cue 2); 0: off
  double min_fill = 0.65;        // footprints filling at least this share are one object...
  double min_cover = 0.8;        // ...unless rectangles cover this share of them; 1: never
  double min_part_side = 0.025;  // metres; cue 3 is off when 0
  int min_part_points = 40;      // fewer points are a fragment, not an object
  // Metres: a part of a cue reaching this on fewer than two of its footprint's sides and its
  // height is a line of a surface (a lid's far rim), not an object; a part of the height cue
  // thinner than this across its footprint is a strip of a surface seen edge-on (a cylinder's
  // silhouette). Both go back to the nearest part. 0 turns the test off.
  double min_part_width = 0.015;

  absl::Status Validate() const;
};

// Parts of the cluster `members` (indices into `points`, map frame, z up): each index in
// exactly one part, the parts in a deterministic order; one part when nothing splits.
std::vector<std::vector<int>> SplitTouching(const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<int>& members,
                                            const SplitOptions& options);

}  // namespace ferret::perception

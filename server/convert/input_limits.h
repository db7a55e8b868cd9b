// InputLimits: the hard limits on what a client may send, beyond those the planner's types fix
// at compile time (world/workspace.h: 64 base poses, 16 head presets, 16 lift levels, 1,024
// configurations, 64 furniture; grid_world.h: 1,000,000 cells, 16 support heights; 24 objects
// a session tracks). One place for ferretd's options, its config file (the same names) and the
// README's "Limits and hardening" table; each refusal names the limit and the field.
#pragma once

#include <cstddef>
#include <cstdint>

#include "absl/status/status.h"

namespace ferret::server {

struct InputLimits {
  // --- CreateSession ---
  int max_labels = 64;                           // SessionConfig.labels entries
  std::size_t max_label_bytes = 16 << 10;        // their keys and values together
  int max_target_images = 16;                    // TargetDescription.images
  std::size_t max_target_image_bytes = 8 << 20;  // each, encoded
  int max_tree_depth = 1000;                     // PlannerOptions.max_depth
  int max_rollout_steps = 1000;                  // PlannerOptions.rollout_max_steps
  int max_session_steps = 10'000;                // PlannerOptions.max_steps
  // --- CreateSession's default budget and each Step's ---
  double max_budget_seconds = 600.0;                  // PlanningBudget.seconds
  std::uint64_t max_budget_simulations = 10'000'000;  // PlanningBudget.simulations
  // --- Step ---
  int max_observation_objects = 256;         // measurement objects in one observation
  std::size_t max_cloud_points = 4'000'000;  // one sensor frame's cloud (640 x 480: 307,200)
  int max_image_side = 8192;                 // width and height of a frame's image, read from
                                             // its header before decoding

  // INVALID_ARGUMENT naming the field: every limit positive (and finite), none beyond what
  // the server's types hold.
  absl::Status Validate() const;

  // What a restart applies to sessions created under other limits: none but the types'.
  static InputLimits Restored();
};

}  // namespace ferret::server

#include "server/convert/input_limits.h"

#include <cmath>
#include <limits>
#include <string_view>

#include <fmt/format.h>

namespace ferret::server {
namespace {

constexpr int kIntCeiling = 1 << 30;

template <typename T>
absl::Status Range(std::string_view name, T value, T low, T high) {
  if (value >= low && value <= high) return absl::OkStatus();
  return absl::InvalidArgumentError(
      fmt::format("{} = {}, must be in [{}, {}]", name, value, low, high));
}

}  // namespace

absl::Status InputLimits::Validate() const {
  const absl::Status checks[] = {
      Range("max_labels", max_labels, 0, kIntCeiling),
      Range<std::size_t>("max_label_bytes", max_label_bytes, 0, std::size_t{1} << 30),
      Range("max_target_images", max_target_images, 0, 1024),
      Range<std::size_t>("max_target_image_bytes", max_target_image_bytes, 1, std::size_t{1} << 30),
      Range("max_tree_depth", max_tree_depth, 1, kIntCeiling),
      Range("max_rollout_steps", max_rollout_steps, 0, kIntCeiling),
      Range("max_session_steps", max_session_steps, 1, kIntCeiling),
      Range("max_budget_seconds", std::isfinite(max_budget_seconds) ? max_budget_seconds : -1.0,
            1e-3, 86'400.0),
      Range<std::uint64_t>("max_budget_simulations", max_budget_simulations, 1,
                           std::uint64_t{1} << 40),
      Range("max_observation_objects", max_observation_objects, 1, kIntCeiling),
      Range<std::size_t>("max_cloud_points", max_cloud_points, 1, std::size_t{1} << 28),
      Range("max_image_side", max_image_side, 1, 1 << 16),
  };
  for (const absl::Status& s : checks) {
    if (!s.ok()) return s;
  }
  return absl::OkStatus();
}

InputLimits InputLimits::Restored() {
  InputLimits l;
  l.max_labels = std::numeric_limits<int>::max();
  l.max_label_bytes = std::numeric_limits<std::size_t>::max();
  l.max_target_images = std::numeric_limits<int>::max();
  l.max_target_image_bytes = std::numeric_limits<std::size_t>::max();
  l.max_tree_depth = kIntCeiling;
  l.max_rollout_steps = kIntCeiling;
  l.max_session_steps = kIntCeiling;
  l.max_budget_seconds = std::numeric_limits<double>::infinity();
  l.max_budget_simulations = std::numeric_limits<std::uint64_t>::max();
  return l;
}

}  // namespace ferret::server

#include "planner/object_search/model_options.h"

#include <cmath>

#include <fmt/format.h>

namespace ferret::planner::object_search {

absl::Status ModelOptions::Validate() const {
  auto bad = [](const char* field, double v, const char* rule) {
    return absl::InvalidArgumentError(fmt::format("ModelOptions::{} = {}, {}", field, v, rule));
  };
  if (!(detection_true_positive > 0.0 && detection_true_positive <= 1.0)) {
    return bad("detection_true_positive", detection_true_positive, "must be in (0, 1]");
  }
  if (!(detection_false_positive >= 0.0 && detection_false_positive < detection_true_positive)) {
    return bad("detection_false_positive", detection_false_positive,
               "must be in [0, detection_true_positive)");
  }
  if (!(detection_full_pixels >= 0.0 && std::isfinite(detection_full_pixels))) {
    return bad("detection_full_pixels", detection_full_pixels, "must be finite and >= 0");
  }
  if (detection_min_octants < 1 || detection_min_octants > 8) {
    return bad("detection_min_octants", detection_min_octants, "must be in [1, 8]");
  }
  if (!(log_odds_hit > 0.0)) return bad("log_odds_hit", log_odds_hit, "must be > 0");
  if (!(log_odds_miss > 0.0)) return bad("log_odds_miss", log_odds_miss, "must be > 0");
  if (n_odds < 1 || n_odds > 8) return bad("n_odds", n_odds, "must be in [1, 8]");
  if (!(declare_threshold > 0.0)) return bad("declare_threshold", declare_threshold, "must be > 0");
  if (!(remove_threshold < 0.0)) return bad("remove_threshold", remove_threshold, "must be < 0");
  if (!(reward_step < 0.0)) return bad("reward_step", reward_step, "must be < 0");
  if (!(reward_declare > -reward_step)) {
    return bad("reward_declare", reward_declare, "must be > |reward_step|");
  }
  if (!(reward_failed_remove <= 0.0)) {
    return bad("reward_failed_remove", reward_failed_remove, "must be <= 0");
  }
  if (!(failed_removal_discount > 0.0 && failed_removal_discount <= 1.0)) {
    return bad("failed_removal_discount", failed_removal_discount, "must be in (0, 1]");
  }
  if (!(discount > 0.0 && discount < 1.0)) return bad("discount", discount, "must be in (0, 1)");
  if (!target_size.allFinite() || (target_size.array() <= 0.0).any()) {
    return bad("target_size.min", target_size.minCoeff(), "all extents must be finite and > 0");
  }
  return absl::OkStatus();
}

}  // namespace ferret::planner::object_search

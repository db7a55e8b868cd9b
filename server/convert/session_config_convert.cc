#include "server/convert/session_config_convert.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <string_view>
#include <tuple>

#include <fmt/format.h>

#include "server/convert/geometry_convert.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;

absl::Status Bad(const std::string& message) { return absl::InvalidArgumentError(message); }

// A session whose target is given by images sees through ferretd's perception, whose detector
// finds a target showing at least 3/4 of itself in 0.99 of views, one showing half to 3/4 in
// 0.7, less in at most half (ferret-perfbench's detection by visible fraction over the suite):
// counted with the model's p_tp, such views' misses ruled the target out.
constexpr int kImageTargetDetectionMinOctants = 6;
// ... and it hits 79 of 80 views of a target showing 3/4 of itself over at least this many
// pixels, but a 3.5 cm eraser of some 200 pixels in only part of them (ferret-perfbench's
// detection by visible pixels over the suite): below it, the model scales the detector's odds
// down with the pixels.
constexpr double kImageTargetDetectionFullPixels = 600.0;
// Quiet steps after which a session whose target is given by images stops moving back to the
// views of them (ferretd's detector gives the same answer to the same view).
constexpr int kImageTargetAvoidRevisitsAfter = 2;

Eigen::Vector3d ToEigen(const v1::Vector3& v) { return {v.x(), v.y(), v.z()}; }

absl::Status WorkspaceFromProto(const v1::Workspace& w, world::Workspace* out) {
  if (!w.has_bounds() || !IsFinite(w.bounds().min()) || !IsFinite(w.bounds().max())) {
    return Bad("workspace.bounds is required and must be finite");
  }
  out->bounds_min = ToEigen(w.bounds().min());
  out->bounds_max = ToEigen(w.bounds().max());
  for (int i = 0; i < w.furniture_size(); ++i) {
    const v1::Furniture& f = w.furniture(i);
    world::Furniture g;
    g.name = f.name();
    switch (f.kind()) {
      case v1::Furniture::KIND_TABLE:
        g.kind = world::Furniture::Kind::kTable;
        break;
      case v1::Furniture::KIND_SHELF:
        g.kind = world::Furniture::Kind::kShelf;
        break;
      case v1::Furniture::KIND_WALL:
        g.kind = world::Furniture::Kind::kWall;
        break;
      case v1::Furniture::KIND_OBSTACLE:
        g.kind = world::Furniture::Kind::kObstacle;
        break;
      default:
        return Bad(
            fmt::format("workspace.furniture[{}].kind = {}, must be TABLE, SHELF, WALL "
                        "or OBSTACLE",
                        i, static_cast<int>(f.kind())));
    }
    auto box = BoxFromProto(f.box(), fmt::format("workspace.furniture[{}].box", i));
    if (!box.ok()) return box.status();
    g.box = *box;
    g.shelf_levels.assign(f.shelf_levels().begin(), f.shelf_levels().end());
    for (double h : g.shelf_levels) {
      if (!std::isfinite(h)) return Bad(fmt::format("workspace.furniture[{}].shelf_levels", i));
    }
    if (f.board_thickness() != 0.0) g.board_thickness = f.board_thickness();
    out->furniture.push_back(std::move(g));
  }
  for (const auto& b : w.base_poses()) {
    out->base_poses.push_back({b.name(), b.pose().x(), b.pose().y(), b.pose().yaw()});
  }
  for (const auto& h : w.head_presets()) out->head_presets.push_back({h.name(), h.pan(), h.tilt()});
  for (const auto& l : w.lift_levels()) out->lift_levels.push_back({l.name(), l.height()});
  out->initial.base = static_cast<int>(w.initial_base_pose());
  out->initial.head = static_cast<int>(w.initial_head_preset());
  out->initial.lift = static_cast<int>(w.initial_lift_level());
  return absl::OkStatus();
}

absl::Status RobotFromProto(const v1::RobotModel& r, world::RobotModel* out) {
  auto base = world::RobotModelByName(r.name().empty() ? "fetch" : r.name());
  if (!base.ok()) return Bad(fmt::format("robot.name: {}", std::string(base.status().message())));
  *out = *base;
  const v1::CameraIntrinsics& c = r.camera();
  const double numbers[] = {c.fx(), c.fy(), c.cx(), c.cy(), c.min_range(), c.max_range()};
  for (double v : numbers) {
    if (!std::isfinite(v) || v < 0.0) return Bad("robot.camera fields must be finite and >= 0");
  }
  if (c.width() != 0) out->camera.width = static_cast<int>(c.width());
  if (c.height() != 0) out->camera.height = static_cast<int>(c.height());
  if (c.fx() != 0.0) out->camera.fx = c.fx();
  if (c.fy() != 0.0) out->camera.fy = c.fy();
  if (c.cx() != 0.0) out->camera.cx = c.cx();
  if (c.cy() != 0.0) out->camera.cy = c.cy();
  if (c.min_range() != 0.0) out->camera.min_range = c.min_range();
  if (c.max_range() != 0.0) out->camera.max_range = c.max_range();
  if (out->camera.max_range <= out->camera.min_range) {
    return Bad(fmt::format("robot.camera.max_range = {} must exceed min_range = {}",
                           out->camera.max_range, out->camera.min_range));
  }
  if (r.has_camera_mount()) {
    if (!IsFinite(r.camera_mount())) return Bad("robot.camera_mount must be finite");
    // The mount's position is the optical centre at zero pan/tilt; the camera looks along the
    // head's x axis and sits the named model's camera_offset ahead of the pan/tilt centre.
    out->head_position =
        ToEigen(r.camera_mount().position()) - Eigen::Vector3d(out->camera_offset, 0.0, 0.0);
  }
  if (!std::isfinite(r.gripper_max_opening()) || r.gripper_max_opening() < 0.0) {
    return Bad("robot.gripper_max_opening must be finite and >= 0");
  }
  if (r.gripper_max_opening() != 0.0) out->gripper_max_opening = r.gripper_max_opening();
  if (!std::isfinite(r.arm_reach()) || r.arm_reach() < 0.0) {
    return Bad("robot.arm_reach must be finite and >= 0");
  }
  if (r.arm_reach() != 0.0) out->arm_reach = r.arm_reach();
  return absl::OkStatus();
}

// Sets `*field` to `value` unless it is 0 (the default); NaN/inf are refused.
absl::Status Take(double value, const char* name, double* field) {
  if (!std::isfinite(value))
    return Bad(fmt::format("planner_options.{} = {}, must be finite", name, value));
  if (value != 0.0) *field = value;
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckBudget(const v1::PlanningBudget& b, std::string_view field,
                         const InputLimits& limits) {
  if (!std::isfinite(b.seconds()) || b.seconds() < 0.0) {
    return Bad(fmt::format("{}.seconds = {}, must be finite and >= 0", field, b.seconds()));
  }
  if (b.seconds() > limits.max_budget_seconds) {
    return Bad(fmt::format("limit max_budget_seconds = {}: {}.seconds = {}",
                           limits.max_budget_seconds, field, b.seconds()));
  }
  if (b.simulations() > limits.max_budget_simulations) {
    return Bad(fmt::format("limit max_budget_simulations = {}: {}.simulations = {}",
                           limits.max_budget_simulations, field, b.simulations()));
  }
  return absl::OkStatus();
}

// The wire enum and the planner table (planner_variant.h) meet by name: PLANNER_KIND_GPOMCP_UCB1
// is the row "gpomcp_ucb1".
constexpr std::string_view kPlannerPrefix = "PLANNER_KIND_";

absl::StatusOr<os::PlannerKind> FromProto(v1::PlannerKind kind) {
  if (kind == v1::PLANNER_KIND_UNSPECIFIED) return os::PlannerKind::kGpomcp;
  std::string name = v1::PlannerKind_Name(kind);
  if (name.rfind(kPlannerPrefix, 0) == 0) name.erase(0, kPlannerPrefix.size());
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const os::PlannerVariant* variant = os::FindPlannerVariant(name);
  if (variant == nullptr) {
    return Bad(fmt::format("planner = {} ({}), not a planner of this server ({})",
                           static_cast<int>(kind), v1::PlannerKind_Name(kind),
                           os::PlannerVariantNames()));
  }
  return variant->kind;
}

v1::PlannerKind ToProto(os::PlannerKind kind) {
  std::string name(kPlannerPrefix);
  for (char c : os::ToString(kind))
    name += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::PlannerKind out = v1::PLANNER_KIND_UNSPECIFIED;
  (void)v1::PlannerKind_Parse(name, &out);  // every row has its wire value (the test checks)
  return out;
}

absl::StatusOr<DomainConfig> FromProto(const v1::SessionConfig& config, const InputLimits& limits) {
  DomainConfig d;
  if (!config.has_workspace()) return Bad("workspace is required");
  if (absl::Status s = WorkspaceFromProto(config.workspace(), &d.workspace); !s.ok()) return s;
  if (absl::Status s = RobotFromProto(config.robot(), &d.workspace.robot); !s.ok()) return s;
  if (absl::Status s = d.workspace.Validate(); !s.ok()) {
    return Bad(fmt::format("workspace: {}", std::string(s.message())));
  }
  // With one configuration the robot has no action that looks again: after the first view,
  // until an object is certain enough to remove or declare, the planner has nothing to choose
  // and the session would end at once.
  if (d.workspace.base_poses.size() * d.workspace.head_presets.size() *
          d.workspace.lift_levels.size() <
      2) {
    return Bad(
        "workspace has one robot configuration (one base pose, head preset and lift level): it "
        "needs at least two, so that the robot can look again");
  }

  const v1::TargetDescription& t = config.target();
  if (t.images_size() > limits.max_target_images) {
    return Bad(fmt::format("limit max_target_images = {}: target.images has {} images",
                           limits.max_target_images, t.images_size()));
  }
  for (int i = 0; i < t.images_size(); ++i) {
    if (t.images(i).size() > limits.max_target_image_bytes) {
      return Bad(fmt::format("limit max_target_image_bytes = {}: target.images[{}] is {} bytes",
                             limits.max_target_image_bytes, i, t.images(i).size()));
    }
  }
  os::SessionOptions& o = d.options;
  if (t.has_expected_size()) {
    if (!IsFinite(t.expected_size())) return Bad("target.expected_size must be finite");
    const Eigen::Vector3d given = ToEigen(t.expected_size());
    for (int i = 0; i < 3; ++i) {
      if (given[i] < 0.0) return Bad("target.expected_size components must be >= 0");
      if (given[i] > 0.0) o.model.target_size[i] = given[i];
    }
  }
  if (!v1::PlannerKind_IsValid(config.planner())) {
    return Bad(fmt::format("planner = {}, unknown", static_cast<int>(config.planner())));
  }
  auto planner = FromProto(config.planner());
  if (!planner.ok()) return planner.status();
  o.planner = *planner;

  const v1::PlannerOptions& p = config.planner_options();
  absl::Status s;
  if (s = Take(p.exploration(), "exploration", &o.pomcp.exploration); !s.ok()) return s;
  if (s = Take(p.belief_distance_weight(), "belief_distance_weight",
               &o.pomcp.belief_distance_weight);
      !s.ok()) {
    return s;
  }
  if (s = Take(p.discount(), "discount", &o.model.discount); !s.ok()) return s;
  if (s = Take(p.rollout_min_discount(), "rollout_min_discount", &o.pomcp.rollout_min_discount);
      !s.ok()) {
    return s;
  }
  if (s = Take(p.reward_step(), "reward_step", &o.model.reward_step); !s.ok()) return s;
  if (s = Take(p.reward_declare(), "reward_declare", &o.model.reward_declare); !s.ok()) return s;
  if (s = Take(p.reward_failed_remove(), "reward_failed_remove", &o.model.reward_failed_remove);
      !s.ok()) {
    return s;
  }
  if (s = Take(p.failed_removal_discount(), "failed_removal_discount",
               &o.model.failed_removal_discount);
      !s.ok()) {
    return s;
  }
  if (s = Take(p.declare_threshold(), "declare_threshold", &o.model.declare_threshold); !s.ok()) {
    return s;
  }
  if (s = Take(p.remove_threshold(), "remove_threshold", &o.model.remove_threshold); !s.ok()) {
    return s;
  }
  if (s = Take(p.grid_resolution(), "grid_resolution", &o.grid.resolution); !s.ok()) return s;
  if (s = Take(p.detection_true_positive(), "detection_true_positive",
               &o.model.detection_true_positive);
      !s.ok()) {
    return s;
  }
  if (s = Take(p.detection_false_positive(), "detection_false_positive",
               &o.model.detection_false_positive);
      !s.ok()) {
    return s;
  }
  constexpr std::uint32_t kIntMax = 1u << 30;
  const std::pair<std::uint32_t, const char*> counts[] = {
      {p.particles(), "particles"},
      {p.max_depth(), "max_depth"},
      {p.rollout_max_steps(), "rollout_max_steps"},
      {p.threads(), "threads"},
      {p.n_odds(), "n_odds"},
      {p.max_steps(), "max_steps"}};
  for (const auto& [v, name] : counts) {
    if (v > kIntMax) return Bad(fmt::format("planner_options.{} = {} is too large", name, v));
  }
  const std::tuple<std::uint32_t, const char*, int, const char*> bounded[] = {
      {p.max_depth(), "max_depth", limits.max_tree_depth, "max_tree_depth"},
      {p.rollout_max_steps(), "rollout_max_steps", limits.max_rollout_steps, "max_rollout_steps"},
      {p.max_steps(), "max_steps", limits.max_session_steps, "max_session_steps"}};
  for (const auto& [v, name, limit, limit_name] : bounded) {
    if (v > static_cast<std::uint32_t>(limit)) {
      return Bad(fmt::format("limit {} = {}: planner_options.{} = {}", limit_name, limit, name, v));
    }
  }
  if (p.detection_min_octants() > 8) {
    return Bad(fmt::format("planner_options.detection_min_octants = {}, must be in [1, 8]",
                           p.detection_min_octants()));
  }
  if (p.detection_min_octants() != 0) {
    o.model.detection_min_octants = static_cast<int>(p.detection_min_octants());
  } else if (t.images_size() > 0) {
    o.model.detection_min_octants = kImageTargetDetectionMinOctants;
  }
  if (!(p.detection_full_pixels() >= 0.0 && std::isfinite(p.detection_full_pixels()))) {
    return Bad(fmt::format("planner_options.detection_full_pixels = {}, must be finite and >= 0",
                           p.detection_full_pixels()));
  }
  if (p.detection_full_pixels() != 0.0) {
    o.model.detection_full_pixels = p.detection_full_pixels();
  } else if (t.images_size() > 0) {
    o.model.detection_full_pixels = kImageTargetDetectionFullPixels;
  }
  if (p.avoid_revisits_after() > static_cast<std::uint32_t>(limits.max_session_steps)) {
    return Bad(
        fmt::format("planner_options.avoid_revisits_after = {}, must be at most the "
                    "server's step limit {}",
                    p.avoid_revisits_after(), limits.max_session_steps));
  }
  if (p.avoid_revisits_after() != 0) {
    o.avoid_revisits_after = static_cast<int>(p.avoid_revisits_after());
  } else if (t.images_size() > 0) {
    o.avoid_revisits_after = kImageTargetAvoidRevisitsAfter;
  }
  if (p.particles() != 0) o.pomcp.particles = static_cast<int>(p.particles());
  if (p.max_depth() != 0) o.pomcp.max_depth = static_cast<int>(p.max_depth());
  if (p.rollout_max_steps() != 0)
    o.pomcp.rollout_max_depth = static_cast<int>(p.rollout_max_steps());
  if (p.threads() != 0) o.pomcp.threads = static_cast<int>(p.threads());
  if (p.n_odds() != 0) o.model.n_odds = static_cast<int>(p.n_odds());
  if (p.max_steps() != 0) o.max_steps = static_cast<int>(p.max_steps());
  if (p.node_budget() != 0) o.pomcp.node_budget = p.node_budget();
  if (p.history_budget_bytes() != 0) {
    if (p.history_budget_bytes() < (1u << 20)) {
      return Bad(fmt::format("planner_options.history_budget_bytes = {}, at least 1 MiB",
                             p.history_budget_bytes()));
    }
    o.pomcp.trajectory_budget_bytes = p.history_budget_bytes();
  }
  if (absl::Status v = o.Validate(); !v.ok()) {
    return Bad(fmt::format("planner_options: {}", std::string(v.message())));
  }

  const v1::PlanningBudget& b = config.default_budget();
  if (absl::Status v = CheckBudget(b, "default_budget", limits); !v.ok()) return v;
  if (b.seconds() > 0.0 || b.simulations() > 0) {
    d.default_budget_seconds = b.seconds();
    d.default_budget_simulations = b.simulations();
  }
  if (config.labels_size() > limits.max_labels) {
    return Bad(fmt::format("limit max_labels = {}: labels has {} entries", limits.max_labels,
                           config.labels_size()));
  }
  std::size_t label_bytes = 0;
  for (const auto& [key, value] : config.labels()) {
    if (key.size() > 128 || value.size() > 1024) {
      return Bad(fmt::format("labels: key '{}' longer than 128 bytes or value longer than 1024",
                             key.substr(0, 32)));
    }
    label_bytes += key.size() + value.size();
  }
  if (label_bytes > limits.max_label_bytes) {
    return Bad(fmt::format("limit max_label_bytes = {}: labels hold {} bytes",
                           limits.max_label_bytes, label_bytes));
  }
  return d;
}

v1::SessionConfig Complete(const v1::SessionConfig& config, const DomainConfig& domain) {
  v1::SessionConfig c = config;
  const os::SessionOptions& o = domain.options;
  c.set_planner(ToProto(o.planner));
  if (c.robot().name().empty()) c.mutable_robot()->set_name(domain.workspace.robot.name);
  v1::PlannerOptions* p = c.mutable_planner_options();
  if (o.pomcp.exploration > 0.0) p->set_exploration(o.pomcp.exploration);
  if (o.pomcp.belief_distance_weight > 0.0) {
    p->set_belief_distance_weight(o.pomcp.belief_distance_weight);
  }
  p->set_discount(o.model.discount);
  p->set_particles(static_cast<std::uint32_t>(o.pomcp.particles));
  p->set_max_depth(static_cast<std::uint32_t>(o.pomcp.max_depth));
  p->set_rollout_min_discount(o.pomcp.rollout_min_discount);
  p->set_rollout_max_steps(static_cast<std::uint32_t>(o.pomcp.rollout_max_depth));
  p->set_node_budget(o.pomcp.node_budget);
  p->set_history_budget_bytes(o.pomcp.trajectory_budget_bytes);
  p->set_threads(static_cast<std::uint32_t>(o.pomcp.threads));
  p->set_reward_step(o.model.reward_step);
  p->set_reward_declare(o.model.reward_declare);
  p->set_reward_failed_remove(o.model.reward_failed_remove);
  p->set_failed_removal_discount(o.model.failed_removal_discount);
  p->set_detection_min_octants(static_cast<std::uint32_t>(o.model.detection_min_octants));
  p->set_detection_full_pixels(o.model.detection_full_pixels);
  p->set_avoid_revisits_after(static_cast<std::uint32_t>(o.avoid_revisits_after));
  p->set_n_odds(static_cast<std::uint32_t>(o.model.n_odds));
  p->set_declare_threshold(o.model.declare_threshold);
  p->set_remove_threshold(o.model.remove_threshold);
  p->set_grid_resolution(o.grid.resolution);
  p->set_detection_true_positive(o.model.detection_true_positive);
  p->set_detection_false_positive(o.model.detection_false_positive);
  p->set_max_steps(static_cast<std::uint32_t>(o.max_steps));
  c.mutable_default_budget()->set_seconds(domain.default_budget_seconds);
  c.mutable_default_budget()->set_simulations(domain.default_budget_simulations);
  v1::Vector3* size = c.mutable_target()->mutable_expected_size();
  size->set_x(o.model.target_size.x());
  size->set_y(o.model.target_size.y());
  size->set_z(o.model.target_size.z());
  return c;
}

}  // namespace ferret::server

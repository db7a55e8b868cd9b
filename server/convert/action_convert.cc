#include "server/convert/action_convert.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "server/convert/geometry_convert.h"

namespace ferret::server {
namespace {

namespace os = planner::object_search;
using Kind = os::ObjectSearchModel::Kind;

void SetPose(double x, double y, double z, double yaw, double pitch, v1::Pose* out) {
  out->mutable_position()->set_x(x);
  out->mutable_position()->set_y(y);
  out->mutable_position()->set_z(z);
  // Yaw about z, then pitch about the new y (a gripper pointing down has pitch pi/2).
  const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
  out->mutable_orientation()->set_w(cy * cp);
  out->mutable_orientation()->set_x(-sy * sp);
  out->mutable_orientation()->set_y(cy * sp);
  out->mutable_orientation()->set_z(sy * cp);
}

// The grid world's most likely level cell, as a box of the target's size standing on it.
world::Box MostLikelyGuess(const os::SearchSession& session) {
  const os::GridWorld& g = session.grid();
  const std::vector<float> p = g.Probabilities();
  world::Box b;
  b.extents = session.options().model.target_size;
  if (p.empty()) {
    b.center = (session.workspace().bounds_min + session.workspace().bounds_max) / 2;
    return b;
  }
  const std::size_t best =
      static_cast<std::size_t>(std::max_element(p.begin(), p.end()) - p.begin());
  int r = 0, c = 0;
  g.Locate(best, &r, &c);
  const Eigen::Vector2d xy = g.CellCenter(r, c);
  b.center = {xy.x(), xy.y(), g.height(best) + b.extents.z() / 2};
  return b;
}

}  // namespace

v1::Action ToProto(const os::ActionChoice& choice, const os::SearchSession& session,
                   std::uint64_t action_id) {
  v1::Action a;
  a.set_action_id(action_id);
  a.set_done(choice.done);
  if (choice.action == planner::kNoAction) return a;
  const world::Workspace& w = session.workspace();
  const auto i = static_cast<std::size_t>(choice.index);
  switch (choice.kind) {
    case Kind::kMoveBase: {
      v1::MoveBase* m = a.mutable_move_base();
      m->set_index(static_cast<std::uint32_t>(choice.index));
      m->mutable_target()->set_x(w.base_poses[i].x);
      m->mutable_target()->set_y(w.base_poses[i].y);
      m->mutable_target()->set_yaw(w.base_poses[i].yaw);
      break;
    }
    case Kind::kMoveHead: {
      v1::MoveHead* m = a.mutable_move_head();
      m->set_index(static_cast<std::uint32_t>(choice.index));
      m->set_pan(w.head_presets[i].pan);
      m->set_tilt(w.head_presets[i].tilt);
      break;
    }
    case Kind::kMoveLift: {
      v1::MoveLift* m = a.mutable_move_lift();
      m->set_index(static_cast<std::uint32_t>(choice.index));
      m->set_height(w.lift_levels[i].height);
      break;
    }
    case Kind::kRemove: {
      const os::TrackedObject& o = session.objects()[i];
      v1::RemoveObject* m = a.mutable_remove_object();
      const os::Box& b = o.latest_box;
      m->set_object_id(o.id);
      BoxToProto(b, m->mutable_box());
      SetPose(b.center.x(), b.center.y(), b.center.z() + b.extents.z() / 2, b.yaw, M_PI / 2,
              m->mutable_grasp_pose());
      SetPose(w.bounds_max.x() + 0.3, b.center.y(), b.center.z(), b.yaw, 0.0,
              m->mutable_place_pose());
      break;
    }
    case Kind::kDeclare: {
      const os::TrackedObject& o = session.objects()[i];
      v1::DeclareTarget* m = a.mutable_declare_target();
      m->set_object_id(o.id);
      BoxToProto(o.latest_box, m->mutable_box());
      m->set_probability(session.TargetProbabilities()[i]);
      break;
    }
    case Kind::kDeclareGuess: {
      v1::DeclareTarget* m = a.mutable_declare_target();
      m->set_object_id(0);
      BoxToProto(MostLikelyGuess(session), m->mutable_box());
      double seen = 0.0;
      for (double p : session.TargetProbabilities()) seen += p;
      m->set_probability(std::max(0.0, 1.0 - seen));
      break;
    }
  }
  return a;
}

absl::StatusOr<std::pair<Kind, int>> OverrideFromProto(const v1::Action& action,
                                                       const os::SearchSession& session) {
  auto object_index = [&](std::uint64_t id) -> int {
    for (std::size_t i = 0; i < session.objects().size(); ++i) {
      if (session.objects()[i].id == id) return static_cast<int>(i);
    }
    return -1;
  };
  const world::Workspace& w = session.workspace();
  auto check = [](std::uint32_t index, std::size_t n, const char* what) -> absl::StatusOr<int> {
    if (index >= n) {
      return absl::InvalidArgumentError(
          fmt::format("action.{}.index = {}, the workspace has {}", what, index, n));
    }
    return static_cast<int>(index);
  };
  switch (action.kind_case()) {
    case v1::Action::kMoveBase: {
      auto i = check(action.move_base().index(), w.base_poses.size(), "move_base");
      if (!i.ok()) return i.status();
      return std::pair{Kind::kMoveBase, *i};
    }
    case v1::Action::kMoveHead: {
      auto i = check(action.move_head().index(), w.head_presets.size(), "move_head");
      if (!i.ok()) return i.status();
      return std::pair{Kind::kMoveHead, *i};
    }
    case v1::Action::kMoveLift: {
      auto i = check(action.move_lift().index(), w.lift_levels.size(), "move_lift");
      if (!i.ok()) return i.status();
      return std::pair{Kind::kMoveLift, *i};
    }
    case v1::Action::kRemoveObject: {
      const int i = object_index(action.remove_object().object_id());
      if (i < 0) {
        return absl::InvalidArgumentError(
            fmt::format("action.remove_object.object_id = {}, unknown to the session",
                        action.remove_object().object_id()));
      }
      return std::pair{Kind::kRemove, i};
    }
    case v1::Action::kDeclareTarget: {
      const std::uint64_t id = action.declare_target().object_id();
      if (id == 0) return std::pair{Kind::kDeclareGuess, 0};
      const int i = object_index(id);
      if (i < 0) {
        return absl::InvalidArgumentError(
            fmt::format("action.declare_target.object_id = {}, unknown to the session", id));
      }
      return std::pair{Kind::kDeclare, i};
    }
    case v1::Action::KIND_NOT_SET:
      break;
  }
  return absl::InvalidArgumentError(
      "action: set one of move_base, move_head, move_lift, "
      "remove_object, declare_target");
}

}  // namespace ferret::server

#include "client/convert/scene_convert.h"

#include <cctype>
#include <limits>

#include <fmt/format.h>

#include <Eigen/Geometry>

namespace ferret::client {
namespace {

namespace os = planner::object_search;

void SetVector(const Eigen::Vector3d& v, v1::Vector3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void SetBox(const world::Box& b, v1::OrientedBox* out) {
  SetVector(b.center, out->mutable_center());
  out->set_yaw(b.yaw);
  SetVector(b.extents, out->mutable_extents());
}

}  // namespace

v1::SessionConfig SessionConfigFor(const sim::Scene& scene) {
  v1::SessionConfig c;
  const world::Workspace& w = scene.workspace;
  v1::Workspace* pw = c.mutable_workspace();
  SetVector(w.bounds_min, pw->mutable_bounds()->mutable_min());
  SetVector(w.bounds_max, pw->mutable_bounds()->mutable_max());
  for (const world::Furniture& f : w.furniture) {
    v1::Furniture* pf = pw->add_furniture();
    pf->set_name(f.name);
    switch (f.kind) {
      case world::Furniture::Kind::kTable:
        pf->set_kind(v1::Furniture::KIND_TABLE);
        break;
      case world::Furniture::Kind::kShelf:
        pf->set_kind(v1::Furniture::KIND_SHELF);
        break;
      case world::Furniture::Kind::kWall:
        pf->set_kind(v1::Furniture::KIND_WALL);
        break;
      case world::Furniture::Kind::kObstacle:
        pf->set_kind(v1::Furniture::KIND_OBSTACLE);
        break;
    }
    SetBox(f.box, pf->mutable_box());
    for (double h : f.shelf_levels) pf->add_shelf_levels(h);
    pf->set_board_thickness(f.board_thickness);
  }
  for (const world::BasePose& b : w.base_poses) {
    v1::BasePose* pb = pw->add_base_poses();
    pb->set_name(b.name);
    pb->mutable_pose()->set_x(b.x);
    pb->mutable_pose()->set_y(b.y);
    pb->mutable_pose()->set_yaw(b.yaw);
  }
  for (const world::HeadPreset& h : w.head_presets) {
    v1::HeadPreset* ph = pw->add_head_presets();
    ph->set_name(h.name);
    ph->set_pan(h.pan);
    ph->set_tilt(h.tilt);
  }
  for (const world::LiftLevel& l : w.lift_levels) {
    v1::LiftLevel* pl = pw->add_lift_levels();
    pl->set_name(l.name);
    pl->set_height(l.height);
  }
  pw->set_initial_base_pose(static_cast<std::uint32_t>(w.initial.base));
  pw->set_initial_head_preset(static_cast<std::uint32_t>(w.initial.head));
  pw->set_initial_lift_level(static_cast<std::uint32_t>(w.initial.lift));

  const world::RobotModel& r = w.robot;
  v1::RobotModel* pr = c.mutable_robot();
  pr->set_name(r.name);
  v1::CameraIntrinsics* cam = pr->mutable_camera();
  cam->set_width(static_cast<std::uint32_t>(r.camera.width));
  cam->set_height(static_cast<std::uint32_t>(r.camera.height));
  cam->set_fx(r.camera.fx);
  cam->set_fy(r.camera.fy);
  cam->set_cx(r.camera.cx);
  cam->set_cy(r.camera.cy);
  cam->set_min_range(r.camera.min_range);
  cam->set_max_range(r.camera.max_range);
  // The wire's mount is the optical centre at zero pan/tilt: the head centre plus the camera's
  // offset along the head's x (the server subtracts the named model's offset again).
  SetVector(r.head_position + Eigen::Vector3d(r.camera_offset, 0.0, 0.0),
            pr->mutable_camera_mount()->mutable_position());
  pr->mutable_camera_mount()->mutable_orientation()->set_w(1.0);
  pr->set_gripper_max_opening(r.gripper_max_opening);
  pr->set_arm_reach(r.arm_reach);
  return c;
}

v1::Observation ToObservation(const world::Measurement& m, const world::Workspace& w,
                              std::uint64_t last_action_id) {
  v1::Observation o;
  v1::RobotState* r = o.mutable_robot();
  const world::BasePose& b = w.base_poses[static_cast<std::size_t>(m.config.base)];
  r->mutable_base_pose()->set_x(b.x);
  r->mutable_base_pose()->set_y(b.y);
  r->mutable_base_pose()->set_yaw(b.yaw);
  r->set_head_pan(w.head_presets[static_cast<std::size_t>(m.config.head)].pan);
  r->set_head_tilt(w.head_presets[static_cast<std::size_t>(m.config.head)].tilt);
  r->set_lift_height(w.lift_levels[static_cast<std::size_t>(m.config.lift)].height);
  r->set_last_action_id(last_action_id);
  switch (m.last_action_outcome) {
    case world::ActionOutcome::kUnspecified:
      r->set_last_action_outcome(v1::ACTION_OUTCOME_UNSPECIFIED);
      break;
    case world::ActionOutcome::kSucceeded:
      r->set_last_action_outcome(v1::ACTION_OUTCOME_SUCCEEDED);
      break;
    case world::ActionOutcome::kFailed:
      r->set_last_action_outcome(v1::ACTION_OUTCOME_FAILED);
      break;
    case world::ActionOutcome::kNotExecuted:
      r->set_last_action_outcome(v1::ACTION_OUTCOME_NOT_EXECUTED);
      break;
  }
  v1::ObjectMeasurements* ms = o.mutable_measurements();
  const Eigen::Isometry3d camera = w.CameraAt(m.config).camera_to_map();
  SetVector(camera.translation(), ms->mutable_camera_pose_in_map()->mutable_position());
  const Eigen::Quaterniond q(camera.linear());
  v1::Quaternion* pq = ms->mutable_camera_pose_in_map()->mutable_orientation();
  pq->set_w(q.w());
  pq->set_x(q.x());
  pq->set_y(q.y());
  pq->set_z(q.z());
  for (const world::MeasuredObject& mo : m.objects) {
    v1::ObjectMeasurement* p = ms->add_objects();
    p->set_track_id(mo.track_id);
    SetBox(mo.box, p->mutable_box());
    p->set_visible_octants(mo.visible_octants);
    p->set_detection_probability(mo.detection_probability);
    p->set_moveability(mo.moveability);
  }
  return o;
}

os::ActionChoice FromProto(const v1::Action& action, const sim::MeasurementWorld& world,
                           std::uint64_t* track) {
  os::ActionChoice c;
  c.done = action.done();
  *track = 0;
  auto nearest = [&](const v1::OrientedBox& pb) -> std::uint64_t {
    world::Box box;
    box.center = Eigen::Vector3d(pb.center().x(), pb.center().y(), pb.center().z());
    box.yaw = pb.yaw();
    box.extents = Eigen::Vector3d(pb.extents().x(), pb.extents().y(), pb.extents().z());
    return world.TrackAt(box);
  };
  using Kind = os::ObjectSearchModel::Kind;
  switch (action.kind_case()) {
    case v1::Action::kMoveBase:
      c.kind = Kind::kMoveBase;
      c.index = static_cast<int>(action.move_base().index());
      break;
    case v1::Action::kMoveHead:
      c.kind = Kind::kMoveHead;
      c.index = static_cast<int>(action.move_head().index());
      break;
    case v1::Action::kMoveLift:
      c.kind = Kind::kMoveLift;
      c.index = static_cast<int>(action.move_lift().index());
      break;
    case v1::Action::kRemoveObject:
      c.kind = Kind::kRemove;
      c.object_id = action.remove_object().object_id();
      *track = nearest(action.remove_object().box());
      break;
    case v1::Action::kDeclareTarget:
      c.object_id = action.declare_target().object_id();
      c.kind = c.object_id == 0 ? Kind::kDeclareGuess : Kind::kDeclare;
      if (c.object_id != 0) *track = nearest(action.declare_target().box());
      break;
    case v1::Action::KIND_NOT_SET:
      c.action = planner::kNoAction;
      return c;
  }
  c.action = 0;  // any real action: the world reads kind and index only
  return c;
}

}  // namespace ferret::client

namespace ferret::client {

// Wire value names are PLANNER_KIND_ + the tools' name in capitals.
constexpr std::string_view kPlannerPrefix = "PLANNER_KIND_";

bool PlannerKindFromName(std::string_view name, v1::PlannerKind* out) {
  if (name.empty()) return false;
  std::string upper(kPlannerPrefix);
  for (char c : name) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  v1::PlannerKind kind = v1::PLANNER_KIND_UNSPECIFIED;
  if (!v1::PlannerKind_Parse(upper, &kind) || kind == v1::PLANNER_KIND_UNSPECIFIED) return false;
  *out = kind;
  return true;
}

std::string PlannerNameFromKind(v1::PlannerKind kind) {
  if (kind == v1::PLANNER_KIND_UNSPECIFIED || !v1::PlannerKind_IsValid(kind)) return "default";
  std::string name = v1::PlannerKind_Name(kind);
  if (name.rfind(kPlannerPrefix, 0) == 0) name.erase(0, kPlannerPrefix.size());
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

std::string ActionName(const v1::Action& a, const world::Workspace& w) {
  auto name = [](const auto& list, std::uint32_t i) -> std::string {
    return i < list.size() ? list[i].name : fmt::format("#{}", i);
  };
  switch (a.kind_case()) {
    case v1::Action::kMoveBase:
      return "move_base " + name(w.base_poses, a.move_base().index());
    case v1::Action::kMoveHead:
      return "move_head " + name(w.head_presets, a.move_head().index());
    case v1::Action::kMoveLift:
      return "move_lift " + name(w.lift_levels, a.move_lift().index());
    case v1::Action::kRemoveObject:
      return fmt::format("remove object {}", a.remove_object().object_id());
    case v1::Action::kDeclareTarget:
      return a.declare_target().object_id() == 0
                 ? std::string("declare guess")
                 : fmt::format("declare object {}", a.declare_target().object_id());
    case v1::Action::KIND_NOT_SET:
      break;
  }
  return "none";
}

}  // namespace ferret::client

#include "client/ros/core/capture_convert.h"

#include <cmath>
#include <cstring>

#include "client/convert/scene_convert.h"
#include "client/sensor_frame_packing.h"

namespace ferret::client::ros_bridge {
namespace {

v1::ActionOutcome ToWire(ExecutionOutcome o) {
  switch (o) {
    case ExecutionOutcome::kNone:
      return v1::ACTION_OUTCOME_UNSPECIFIED;
    case ExecutionOutcome::kSucceeded:
      return v1::ACTION_OUTCOME_SUCCEEDED;
    case ExecutionOutcome::kFailed:
      return v1::ACTION_OUTCOME_FAILED;
    case ExecutionOutcome::kNotExecuted:
      return v1::ACTION_OUTCOME_NOT_EXECUTED;
  }
  return v1::ACTION_OUTCOME_UNSPECIFIED;
}

ExecutionOutcome FromWire(v1::ActionOutcome o) {
  switch (o) {
    case v1::ACTION_OUTCOME_SUCCEEDED:
      return ExecutionOutcome::kSucceeded;
    case v1::ACTION_OUTCOME_FAILED:
      return ExecutionOutcome::kFailed;
    case v1::ACTION_OUTCOME_NOT_EXECUTED:
      return ExecutionOutcome::kNotExecuted;
    default:
      return ExecutionOutcome::kNone;
  }
}

Pose3 FromWire(const v1::Pose& p) {
  return {p.position().x(),    p.position().y(),    p.position().z(),   p.orientation().w(),
          p.orientation().x(), p.orientation().y(), p.orientation().z()};
}

void ToWire(const Pose3& p, v1::Pose* out) {
  out->mutable_position()->set_x(p.x);
  out->mutable_position()->set_y(p.y);
  out->mutable_position()->set_z(p.z);
  out->mutable_orientation()->set_w(p.qw);
  out->mutable_orientation()->set_x(p.qx);
  out->mutable_orientation()->set_y(p.qy);
  out->mutable_orientation()->set_z(p.qz);
}

Box FromWire(const v1::OrientedBox& b) {
  Box out;
  out.pose = {b.center().x(),       b.center().y(), b.center().z(), std::cos(b.yaw() / 2), 0, 0,
              std::sin(b.yaw() / 2)};
  out.yaw = b.yaw();
  out.sx = b.extents().x();
  out.sy = b.extents().y();
  out.sz = b.extents().z();
  return out;
}

void ToWire(const Box& b, v1::OrientedBox* out) {
  out->mutable_center()->set_x(b.pose.x);
  out->mutable_center()->set_y(b.pose.y);
  out->mutable_center()->set_z(b.pose.z);
  out->set_yaw(b.yaw);
  out->mutable_extents()->set_x(b.sx);
  out->mutable_extents()->set_y(b.sy);
  out->mutable_extents()->set_z(b.sz);
}

template <typename List>
std::string NameAt(const List& list, std::uint32_t i) {
  return i < list.size() ? list[i].name : std::string();
}

// Little-endian values to and from the wire's bytes (the machines ferret runs on are
// little-endian, as the wire is).
template <typename T>
std::vector<T> Values(const std::string& bytes) {
  std::vector<T> out(bytes.size() / sizeof(T));
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}

template <typename T>
std::string Bytes(const std::vector<T>& values) {
  return {reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T)};
}

}  // namespace

v1::Observation ToObservation(const SensorCapture& c) {
  v1::Observation o;
  v1::RobotState* r = o.mutable_robot();
  r->mutable_base_pose()->set_x(c.base_in_map.x);
  r->mutable_base_pose()->set_y(c.base_in_map.y);
  r->mutable_base_pose()->set_yaw(c.base_in_map.yaw);
  r->set_head_pan(c.head_pan);
  r->set_head_tilt(c.head_tilt);
  r->set_lift_height(c.lift_height);
  r->set_last_action_id(c.last_action_id);
  r->set_last_action_outcome(ToWire(c.last_outcome));
  v1::SensorFrame* f = o.mutable_sensor_frame();
  if (!c.depth_mm.empty() || !c.depth_m.empty()) {
    v1::DepthImage* d = f->mutable_depth();
    d->set_width(c.width);
    d->set_height(c.height);
    if (!c.depth_mm.empty()) {
      d->set_encoding(v1::DepthImage::ENCODING_MONO16_MM);
      d->set_data(Bytes(c.depth_mm));
    } else {
      d->set_encoding(v1::DepthImage::ENCODING_F32_M);
      d->set_data(Bytes(c.depth_m));
    }
  } else {
    *f->mutable_cloud() = PackXyzFloats(c.xyz, c.width, c.height);
  }
  if (!c.bgr.empty()) {
    v1::Image* image = f->mutable_image();
    image->set_encoding(v1::Image::ENCODING_BGR8);
    image->set_width(c.camera.width);
    image->set_height(c.camera.height);
    image->set_data(c.bgr.data(), c.bgr.size());
  }
  v1::CameraIntrinsics* in = f->mutable_intrinsics();
  in->set_width(c.camera.width);
  in->set_height(c.camera.height);
  in->set_fx(c.camera.fx);
  in->set_fy(c.camera.fy);
  in->set_cx(c.camera.cx);
  in->set_cy(c.camera.cy);
  ToWire(c.camera_in_base, f->mutable_camera_pose());
  f->set_stamp(c.stamp);
  return o;
}

SensorCapture ToCapture(const v1::Observation& o) {
  SensorCapture c;
  const v1::SensorFrame& f = o.sensor_frame();
  const v1::DepthImage::Encoding depth =
      f.has_depth() ? f.depth().encoding() : v1::DepthImage::ENCODING_UNSPECIFIED;
  const bool raw_depth =
      depth == v1::DepthImage::ENCODING_MONO16_MM || depth == v1::DepthImage::ENCODING_F32_M;
  if (!o.has_sensor_frame() ||
      (!raw_depth && f.cloud().encoding() != v1::PointCloud::ENCODING_XYZ_F32)) {
    return c;
  }
  const v1::RobotState& r = o.robot();
  c.base_in_map = {r.base_pose().x(), r.base_pose().y(), r.base_pose().yaw()};
  c.head_pan = r.head_pan();
  c.head_tilt = r.head_tilt();
  c.lift_height = r.lift_height();
  c.last_action_id = r.last_action_id();
  c.last_outcome = FromWire(r.last_action_outcome());
  if (depth == v1::DepthImage::ENCODING_MONO16_MM) {
    c.depth_mm = Values<std::uint16_t>(f.depth().data());
  } else if (depth == v1::DepthImage::ENCODING_F32_M) {
    c.depth_m = Values<float>(f.depth().data());
  } else {
    c.xyz = Values<float>(f.cloud().data());
  }
  c.width = raw_depth ? f.depth().width() : f.cloud().width();
  c.height = raw_depth ? f.depth().height() : f.cloud().height();
  if (f.image().encoding() == v1::Image::ENCODING_BGR8) {
    c.bgr.assign(f.image().data().begin(), f.image().data().end());
  }
  c.camera = {f.intrinsics().width(), f.intrinsics().height(), f.intrinsics().fx(),
              f.intrinsics().fy(),    f.intrinsics().cx(),     f.intrinsics().cy()};
  c.camera_in_base = FromWire(f.camera_pose());
  c.stamp = f.stamp();
  return c;
}

PlannedStep ToPlannedStep(const v1::StepReply& reply, const world::Workspace& w) {
  PlannedStep s;
  const v1::Action& a = reply.action();
  s.session_id = reply.session_id();
  s.sequence = reply.sequence();
  s.action_id = a.action_id();
  s.name = ActionName(a, w);
  s.done = a.done();
  s.overridden = a.overridden();
  switch (a.kind_case()) {
    case v1::Action::kMoveBase:
      s.kind = ActionKind::kMoveBase;
      s.index = a.move_base().index();
      s.config_name = NameAt(w.base_poses, s.index);
      s.base_pose = {a.move_base().target().x(), a.move_base().target().y(),
                     a.move_base().target().yaw()};
      break;
    case v1::Action::kMoveHead:
      s.kind = ActionKind::kMoveHead;
      s.index = a.move_head().index();
      s.config_name = NameAt(w.head_presets, s.index);
      s.head_pan = a.move_head().pan();
      s.head_tilt = a.move_head().tilt();
      break;
    case v1::Action::kMoveLift:
      s.kind = ActionKind::kMoveLift;
      s.index = a.move_lift().index();
      s.config_name = NameAt(w.lift_levels, s.index);
      s.lift_height = a.move_lift().height();
      break;
    case v1::Action::kRemoveObject:
      s.kind = ActionKind::kRemoveObject;
      s.object_id = a.remove_object().object_id();
      s.box = FromWire(a.remove_object().box());
      s.grasp_pose = FromWire(a.remove_object().grasp_pose());
      s.place_pose = FromWire(a.remove_object().place_pose());
      break;
    case v1::Action::kDeclareTarget:
      s.kind = ActionKind::kDeclareTarget;
      s.object_id = a.declare_target().object_id();
      s.box = FromWire(a.declare_target().box());
      s.probability = a.declare_target().probability();
      break;
    case v1::Action::KIND_NOT_SET:
      break;
  }
  s.objects = reply.belief().objects();
  s.best_object_id = reply.belief().best_object_id();
  s.best_target_probability = reply.belief().best_target_probability();
  const v1::PlanStats& st = reply.stats();
  s.server_seconds = st.perception_seconds() + st.belief_update_seconds() + st.replay_seconds() +
                     st.planning_seconds() + st.queue_seconds();
  return s;
}

v1::Action ToAction(const PlannedStep& s) {
  v1::Action a;
  a.set_action_id(s.action_id);
  a.set_done(s.done);
  a.set_overridden(s.overridden);
  switch (s.kind) {
    case ActionKind::kMoveBase: {
      v1::MoveBase* m = a.mutable_move_base();
      m->set_index(s.index);
      m->mutable_target()->set_x(s.base_pose.x);
      m->mutable_target()->set_y(s.base_pose.y);
      m->mutable_target()->set_yaw(s.base_pose.yaw);
      break;
    }
    case ActionKind::kMoveHead:
      a.mutable_move_head()->set_index(s.index);
      a.mutable_move_head()->set_pan(s.head_pan);
      a.mutable_move_head()->set_tilt(s.head_tilt);
      break;
    case ActionKind::kMoveLift:
      a.mutable_move_lift()->set_index(s.index);
      a.mutable_move_lift()->set_height(s.lift_height);
      break;
    case ActionKind::kRemoveObject: {
      v1::RemoveObject* r = a.mutable_remove_object();
      r->set_object_id(s.object_id);
      ToWire(s.box, r->mutable_box());
      ToWire(s.grasp_pose, r->mutable_grasp_pose());
      ToWire(s.place_pose, r->mutable_place_pose());
      break;
    }
    case ActionKind::kDeclareTarget: {
      v1::DeclareTarget* d = a.mutable_declare_target();
      d->set_object_id(s.object_id);
      ToWire(s.box, d->mutable_box());
      d->set_probability(s.probability);
      break;
    }
    case ActionKind::kNone:
      break;
  }
  return a;
}

BeliefView ToBeliefView(const v1::Belief& belief, const world::Workspace& w,
                        std::uint64_t declared_object_id, double min_probability) {
  BeliefView v;
  for (const v1::ObjectBelief& o : belief.objects()) {
    v.objects.push_back({o.object_id(), FromWire(o.box()), o.target_probability(), o.removed()});
  }
  const v1::GridWorld& g = belief.grid();
  v.cell_size = g.resolution();
  const std::size_t cells = static_cast<std::size_t>(g.rows()) * g.cols();
  auto add_cells = [&](const std::string& bytes, double z) {
    const std::vector<float> p = Values<float>(bytes);
    if (p.size() != cells) return;
    for (std::size_t i = 0; i < cells; ++i) {
      if (!(p[i] >= min_probability) || p[i] <= 0) continue;
      const std::size_t row = i / g.cols();  // whole rows: integer division on purpose
      const double r = static_cast<double>(row), c = static_cast<double>(i - row * g.cols());
      v.guess.push_back({g.origin().x() + (c + 0.5) * g.resolution(),
                         g.origin().y() + (r + 0.5) * g.resolution(), z, p[i]});
    }
  };
  if (g.levels_size() > 0) {
    for (const v1::GridLevel& level : g.levels()) add_cells(level.probabilities(), level.height());
  } else {
    add_cells(g.probabilities(), w.bounds_min.z());
  }
  for (const world::BasePose& b : w.base_poses) v.base_poses.push_back({b.name, {b.x, b.y, b.yaw}});
  v.declared_object_id = declared_object_id;
  return v;
}

}  // namespace ferret::client::ros_bridge

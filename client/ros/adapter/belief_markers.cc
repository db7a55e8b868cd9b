#include "client/ros/adapter/belief_markers.h"

#include <algorithm>
#include <cstdio>

#include "client/ros/adapter/ros_convert.h"

namespace ferret::client::ros_bridge {
namespace {

std_msgs::ColorRGBA Colour(double r, double g, double b, double a) {
  std_msgs::ColorRGBA c;
  c.r = static_cast<float>(r);
  c.g = static_cast<float>(g);
  c.b = static_cast<float>(b);
  c.a = static_cast<float>(a);
  return c;
}

visualization_msgs::Marker Base(const std::string& ns, int id, int type, const std::string& frame,
                                const ros::Time& stamp) {
  visualization_msgs::Marker m;
  m.header.frame_id = frame;
  m.header.stamp = stamp;
  m.ns = ns;
  m.id = id;
  m.type = type;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1;
  return m;
}

}  // namespace

visualization_msgs::MarkerArray BeliefMarkers(const BeliefView& belief, const std::string& frame,
                                              const ros::Time& stamp) {
  using visualization_msgs::Marker;
  visualization_msgs::MarkerArray out;
  Marker clear;
  clear.header.frame_id = frame;
  clear.header.stamp = stamp;
  clear.action = Marker::DELETEALL;
  out.markers.push_back(clear);

  int id = 0;
  for (const ObjectView& o : belief.objects) {
    Marker box = Base("objects", id, Marker::CUBE, frame, stamp);
    box.pose = ToPoseMessage(o.box.pose);
    box.scale.x = o.box.sx;
    box.scale.y = o.box.sy;
    box.scale.z = o.box.sz;
    const double p = std::clamp(o.target_probability, 0.0, 1.0);
    box.color = o.removed ? Colour(0.5, 0.5, 0.5, 0.3) : Colour(p, 0.1, 1 - p, 0.8);
    out.markers.push_back(box);

    Marker label = Base("labels", id, Marker::TEXT_VIEW_FACING, frame, stamp);
    label.pose.position = box.pose.position;
    label.pose.position.z += o.box.sz / 2 + 0.05;
    label.scale.z = 0.04;
    label.color = Colour(1, 1, 1, 1);
    char text[64];
    std::snprintf(text, sizeof text, "%llu: %.2f", static_cast<unsigned long long>(o.id), p);
    label.text = text;
    out.markers.push_back(label);

    if (o.id == belief.declared_object_id && o.id != 0) {
      Marker declared = box;
      declared.ns = "declared";
      declared.id = 0;
      declared.scale.x *= 1.1;
      declared.scale.y *= 1.1;
      declared.scale.z *= 1.1;
      declared.color = Colour(0.1, 0.9, 0.1, 0.6);
      out.markers.push_back(declared);
    }
    ++id;
  }

  if (!belief.guess.empty()) {
    Marker cells = Base("guess", 0, Marker::CUBE_LIST, frame, stamp);
    const double peak = std::max_element(belief.guess.begin(), belief.guess.end(),
                                         [](const GuessCell& a, const GuessCell& b) {
                                           return a.probability < b.probability;
                                         })
                            ->probability;
    cells.scale.x = cells.scale.y = belief.cell_size * 0.9;
    cells.scale.z = 0.005;
    for (const GuessCell& g : belief.guess) {
      geometry_msgs::Point p;
      p.x = g.x;
      p.y = g.y;
      p.z = g.z + 0.003;
      cells.points.push_back(p);
      cells.colors.push_back(Colour(1.0, 0.6, 0.0, 0.15 + 0.85 * g.probability / peak));
    }
    out.markers.push_back(cells);
  }

  int pose_id = 0;
  for (const auto& [name, pose] : belief.base_poses) {
    Marker arrow = Base("base_poses", pose_id++, Marker::ARROW, frame, stamp);
    arrow.pose = ToPoseMessage(PlanarPose3(pose));
    arrow.scale.x = 0.3;
    arrow.scale.y = 0.05;
    arrow.scale.z = 0.05;
    arrow.color = Colour(0.9, 0.9, 0.2, 0.8);
    out.markers.push_back(arrow);
  }
  return out;
}

}  // namespace ferret::client::ros_bridge

#include "perception/frame.h"

namespace ferret::perception {

Eigen::Isometry3d Pose2D::ToIsometry() const {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translate(Eigen::Vector3d(x, y, 0.0));
  t.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  return t;
}

}  // namespace ferret::perception

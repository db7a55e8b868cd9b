// What a robot integrator writes to search with ferret through ROS: the executive that carries
// out each planned action on the robot and reports it. Everything else (frames, tf, joints,
// ferretd, the goal) is ferret_ros_bridge's. The four robot calls below are placeholders for
// the robot's own (move_base, a head and torso controller, MoveIt with a grasp planner).
#include <ferret_msgs/ActionDone.h>
#include <ferret_msgs/PlannedAction.h>
#include <ros/ros.h>

namespace {

bool DriveTo(const geometry_msgs::Pose2D&) { return true; }
bool PointHead(double /*pan*/, double /*tilt*/) { return true; }
bool SetLift(double /*height*/) { return true; }
bool PickAndPlace(const geometry_msgs::Pose& /*grasp*/, const geometry_msgs::Pose& /*place*/) {
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ferret_executive_example");
  ros::NodeHandle nh;
  ros::Publisher done = nh.advertise<ferret_msgs::ActionDone>("action_done", 10);
  ros::Subscriber planned = nh.subscribe<ferret_msgs::PlannedAction>(
      "planned_action", 10, [&](const ferret_msgs::PlannedActionConstPtr& a) {
        using A = ferret_msgs::PlannedAction;
        bool ok = true;
        switch (a->kind) {
          case A::MOVE_BASE:
            ok = DriveTo(a->base_pose);
            break;
          case A::MOVE_HEAD:
            ok = PointHead(a->head_pan, a->head_tilt);
            break;
          case A::MOVE_LIFT:
            ok = SetLift(a->lift_height);
            break;
          case A::REMOVE_OBJECT:
            ok = PickAndPlace(a->grasp_pose, a->place_pose);
            break;
          default:
            return;  // DECLARE_TARGET or NONE: the search is over
        }
        ferret_msgs::ActionDone d;
        d.header.stamp = ros::Time::now();  // frames after this one show the result
        d.action_id = a->action_id;
        d.outcome = ok ? d.SUCCEEDED : d.FAILED;
        done.publish(d);
      });
  ros::spin();
}

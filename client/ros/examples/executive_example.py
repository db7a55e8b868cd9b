#!/usr/bin/python3
"""What a robot integrator writes in Python to search with ferret through ROS: the executive.

It carries out each ferret_msgs/PlannedAction ferret_ros_bridge publishes and reports it with
ferret_msgs/ActionDone; the bridge does the rest (frames, tf, joints, ferretd, the goal). The
four robot calls are placeholders for the robot's own. Needs the generated Python messages on
the path: PYTHONPATH=build/release/client/ros/python (README "ROS").
"""

import rospy
from ferret_msgs.msg import ActionDone, PlannedAction


def drive_to(pose):  # e.g. a move_base goal
    return True


def point_head(pan, tilt):
    return True


def set_lift(height):
    return True


def pick_and_place(grasp, place):  # e.g. MoveIt with a grasp planner
    return True


def main():
    rospy.init_node("ferret_executive_example")
    done = rospy.Publisher("action_done", ActionDone, queue_size=10)

    def execute(a):
        if a.kind == PlannedAction.MOVE_BASE:
            ok = drive_to(a.base_pose)
        elif a.kind == PlannedAction.MOVE_HEAD:
            ok = point_head(a.head_pan, a.head_tilt)
        elif a.kind == PlannedAction.MOVE_LIFT:
            ok = set_lift(a.lift_height)
        elif a.kind == PlannedAction.REMOVE_OBJECT:
            ok = pick_and_place(a.grasp_pose, a.place_pose)
        else:
            return  # DECLARE_TARGET or NONE: the search is over
        report = ActionDone(action_id=a.action_id,
                            outcome=ActionDone.SUCCEEDED if ok else ActionDone.FAILED)
        report.header.stamp = rospy.Time.now()  # frames after this one show the result
        done.publish(report)

    rospy.Subscriber("planned_action", PlannedAction, execute, queue_size=10)
    rospy.spin()


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""Sends ferret_ros_bridge a find_object goal from Python and prints the result as JSON.

  find_object_example.py TARGET_IMAGE...

The Python counterpart of ferret_find_object (without its options): the goal carries the
target's reference images, feedback lines go to stderr, the result to stdout. Exits 0 when the
target was declared. Needs PYTHONPATH=build/release/client/ros/python (README "ROS").
"""

import json
import sys

import actionlib
import rospy
from ferret_msgs.msg import FindObjectAction, FindObjectGoal, FindObjectResult
from sensor_msgs.msg import CompressedImage

STATUS = {FindObjectResult.FOUND: "found", FindObjectResult.STOPPED: "stopped",
          FindObjectResult.FAILED: "failed", FindObjectResult.PREEMPTED: "preempted"}


def main():
    rospy.init_node("ferret_find_object_example", anonymous=True)
    goal = FindObjectGoal()
    for path in rospy.myargv(sys.argv)[1:]:
        with open(path, "rb") as f:
            goal.target_images.append(
                CompressedImage(format="png" if path.endswith(".png") else "jpeg", data=f.read()))
    client = actionlib.SimpleActionClient("find_object", FindObjectAction)
    if not client.wait_for_server(rospy.Duration(60)):
        sys.exit("find_object_example: no find_object server")

    def feedback(f):
        print("step %d: %s  P=%.3f" % (f.step, f.action, f.best_target_probability),
              file=sys.stderr, flush=True)

    client.send_goal(goal, feedback_cb=feedback)
    client.wait_for_result()
    r = client.get_result()
    print(json.dumps({"status": STATUS.get(r.status, "failed"), "message": r.message,
                      "session_id": r.session_id, "steps": r.steps, "object_id": r.object_id,
                      "probability": r.probability}))
    return 0 if r.status == FindObjectResult.FOUND else 1


if __name__ == "__main__":
    sys.exit(main())

# One action ferretd planned, for the robot's executive to execute. Poses are in the map frame
# (header.frame_id). Execute it, then publish ferret_msgs/ActionDone with the same action_id;
# the bridge then takes the first frame stamped at or after that report.
uint8 NONE=0            # no action: the search stopped (done is set)
uint8 MOVE_BASE=1       # drive to base_pose (the workspace's base pose `index`, `config_name`)
uint8 MOVE_HEAD=2       # point the head to head_pan, head_tilt (preset `index`)
uint8 MOVE_LIFT=3       # raise or lower the lift to lift_height (level `index`)
uint8 REMOVE_OBJECT=4   # grasp object `object_id` at grasp_pose, put it down at place_pose
uint8 DECLARE_TARGET=5  # the target is object `object_id` (0: the guessed unseen one) in `box`

std_msgs/Header header
string session_id
uint64 sequence     # the step this answers
uint64 action_id    # echo it in ActionDone
uint8 kind
string name         # e.g. "move_base front", "remove object 3"
bool done           # the search ends with this action
bool overridden     # an operator chose it instead of the planner

uint32 index
string config_name
geometry_msgs/Pose2D base_pose
float64 head_pan    # radians, + = left
float64 head_tilt   # radians, + = down
float64 lift_height # metres

uint64 object_id
ferret_msgs/ObjectBox box
geometry_msgs/Pose grasp_pose
geometry_msgs/Pose place_pose
float64 probability # DECLARE_TARGET: the belief that it is the target

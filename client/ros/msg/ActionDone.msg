# The robot's executive reports that it finished (or gave up on) a PlannedAction.
uint8 SUCCEEDED=1
uint8 FAILED=2        # tried and failed: a grasp slipped, the base was blocked
uint8 NOT_EXECUTED=3  # skipped, e.g. an operator intervened

std_msgs/Header header  # stamp: when the action finished; frames before it are not used
uint64 action_id
uint8 outcome

# An object's box: centre and orientation (a rotation about +z), and full side lengths.
geometry_msgs/Pose pose
geometry_msgs/Vector3 size

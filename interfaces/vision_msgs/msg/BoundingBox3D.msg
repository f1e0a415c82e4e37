# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A 3D box: the pose of its center and its full size along the box's own axes, in meters.

geometry_msgs/Pose center
geometry_msgs/Vector3 size

# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A 2D position in pixels and a rotation in radians, counterclockwise positive.

vision_msgs/Point2D position
float64 theta

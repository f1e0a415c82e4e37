# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# Class scores of one input (an image, a point cloud), without a position.

std_msgs/Header header
vision_msgs/ObjectHypothesis[] results

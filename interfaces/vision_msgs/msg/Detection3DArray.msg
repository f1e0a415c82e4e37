# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# The 3D detections of one input.

std_msgs/Header header
vision_msgs/Detection3D[] detections

# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A pipeline's class ids and their names, and its score threshold (0..1); published once, latched.

std_msgs/Header header
vision_msgs/VisionClass[] class_map
float32 threshold

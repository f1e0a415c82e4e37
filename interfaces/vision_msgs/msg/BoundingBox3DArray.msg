# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# Several 3D boxes in one frame.

std_msgs/Header header
vision_msgs/BoundingBox3D[] boxes

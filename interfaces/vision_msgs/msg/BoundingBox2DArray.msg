# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# Several 2D boxes of one image.

std_msgs/Header header
vision_msgs/BoundingBox2D[] boxes

# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A 2D box in an image, rotated about its center; pixels, as floating point.

vision_msgs/Pose2D center
float64 size_x
float64 size_y

# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A point in pixel coordinates: x to the right, y down (as in sensor_msgs/Image).

float64 x
float64 y

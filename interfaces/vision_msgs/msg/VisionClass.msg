# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# One entry of a class map: a numeric class id and its name (65535 is by convention "unlabeled").

uint16 class_id
string class_name

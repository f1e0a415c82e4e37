# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# One class hypothesis: the class id (a string) and its score, by convention in [0, 1].

string class_id
float64 score

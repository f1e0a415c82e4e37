# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# A class hypothesis and the object's pose (with covariance) under that hypothesis.

vision_msgs/ObjectHypothesis hypothesis
geometry_msgs/PoseWithCovariance pose

# Mirrors the interface of vision_msgs 4.1.1 (ROS 2 Jazzy release): same fields, same order, same type hash.
# Meta-information of a vision pipeline: its name, where its class database is, and that database's version.

std_msgs/Header header
string method
string database_location
int32 database_version

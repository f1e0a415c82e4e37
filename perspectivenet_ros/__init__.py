"""PerspectiveNet's ROS 2 glue: message conversion, the detector node, markers and bag replay."""

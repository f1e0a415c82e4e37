"""PerspectiveNet core: geometry, data, model, training and evaluation, with no ROS imports."""

__version__ = "0.1.0"

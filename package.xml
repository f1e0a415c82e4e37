<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>perspectivenet_ros</name>
  <version>0.1.0</version>
  <description>
    PerspectiveNet: monocular 3D object detection from one RGB image, with perspective
    points. Installs the ROS-free core (perspectivenet_core) and the ROS 2 node and tools
    (perspectivenet_ros).
  </description>
  <maintainer email="perspectivenet@example.com">PerspectiveNet maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS 2 packages (rclpy includes rclpy.lifecycle). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <!-- ~/detections, ~/detections_2d, ~/label_info (ros-jazzy-vision-msgs; make venv builds it where missing) -->
  <exec_depend>vision_msgs</exec_depend>

  <!-- Run time (the node, the replay, the evaluation, training): Python libraries with system rosdep keys. -->
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-torchvision</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <!-- Run time: Python libraries that rosdep installs with pip. -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-timm-pip</exec_depend>
  <!-- No rosdep key exists for safetensors: requirements-jazzy.txt installs it; nor for the
       EfficientNet-Lite0 ImageNet weights wheel that training a new model reads: requirements-train.txt. -->

  <!-- Tests only (rosdep install ... dependency types test). -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-shapely</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <!-- No rosdep key exists for pycocotools or efficientnet-lite-pytorch: requirements-test-jazzy.txt. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

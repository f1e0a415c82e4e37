<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The vision_msgs 4.1.1 interface (ROS 2 Jazzy's release, rosdep key vision_msgs), for the venv route only:
     tools/build_vision_msgs.py builds it into the venv when `import vision_msgs` fails. A ROS 2 install
     uses the system package; COLCON_IGNORE keeps colcon from ever building this one in a workspace. -->
<package format="3">
  <name>vision_msgs</name>
  <version>4.1.1</version>
  <description>
    Messages for computer vision pipelines such as object detectors: 2D and 3D detections,
    bounding boxes, class hypotheses and label maps (the interface of vision_msgs 4.1.1).
  </description>
  <maintainer email="perspectivenet@example.com">PerspectiveNet maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

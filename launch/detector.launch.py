"""Launch the PerspectiveNet detector with a parameters file and the camera's topics.

    ros2 launch perspectivenet_ros detector.launch.py image:=/camera/color/image_raw \
        camera_info:=/camera/color/camera_info [imu:=/camera/imu] [params_file:=my.yaml] \
        [namespace:=front] [lifecycle:=true] [rviz:=true]

Defaults: the installed ``config/detector.yaml`` (model, gravity source and every other
parameter are set there or in your own file), the camera topics of docs/design.md
(``/camera/image_raw``, ``/camera/camera_info``, ``/imu/data``); with ``compressed: true`` in
the parameters the node reads ``<image>/compressed`` (e.g. ``/camera/image_raw/compressed``).
``lifecycle:=true`` starts the managed node ``detector_lifecycle`` (then ``ros2 lifecycle set
/perspectivenet configure`` and ``activate``). ``dds_profile`` (default:
``$FASTRTPS_DEFAULT_PROFILES_FILE`` if set, else the installed ``config/fastdds_large_frames.xml``) is
set as ``FASTRTPS_DEFAULT_PROFILES_FILE`` for every process this launch starts after it (include your
camera driver's launch below it, and raw frames reach the node over shared memory without loss).
``rviz:=true`` also starts RViz2 with the installed ``rviz/detector.rviz`` (markers, overlay, TF; fixed
frame ``camera_optical_frame``): it needs ``rviz2`` installed (``ros-jazzy-rviz2``; this package does
not depend on it); with a ``namespace`` the view's topics (``/perspectivenet/…``) are not the node's:
pick them in RViz.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import EnvironmentVariable, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = "perspectivenet_ros"
PROFILE_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: The node's input names and the launch argument (same name) that remaps each.
INPUTS = (("image", "/camera/image_raw"), ("camera_info", "/camera/camera_info"), ("imu", "/imu/data"))


def generate_launch_description() -> LaunchDescription:
    arguments = [DeclareLaunchArgument(name, default_value=topic, description=f"topic the node's '{name}' reads")
                 for name, topic in INPUTS]
    arguments += [
        DeclareLaunchArgument("params_file", description="node parameters (YAML)",
                              default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), "config",
                                                                  "detector.yaml"])),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the node"),
        DeclareLaunchArgument("lifecycle", default_value="false", description="start the managed (lifecycle) node"),
        DeclareLaunchArgument("rviz", default_value="false",
                              description="also start rviz2 with the installed rviz/detector.rviz (needs rviz2)"),
        DeclareLaunchArgument("dds_profile", description="Fast DDS profile (FASTRTPS_DEFAULT_PROFILES_FILE)",
                              default_value=EnvironmentVariable(PROFILE_VARIABLE, default_value=PathJoinSubstitution(
                                  [FindPackageShare(PACKAGE), "config", "fastdds_large_frames.xml"]))),
    ]
    common = dict(package=PACKAGE, name="perspectivenet", namespace=LaunchConfiguration("namespace"),
                  output="screen", parameters=[LaunchConfiguration("params_file")],
                  remappings=[(name, LaunchConfiguration(name)) for name, _ in INPUTS]
                  # compressed:=true reads image/compressed: image_transport's name beside the image topic
                  + [("image/compressed", [LaunchConfiguration("image"), "/compressed"])])
    lifecycle = LaunchConfiguration("lifecycle")
    return LaunchDescription([
        *arguments,
        SetEnvironmentVariable(PROFILE_VARIABLE, LaunchConfiguration("dds_profile")),
        Node(executable="detector", condition=UnlessCondition(lifecycle), **common),
        LifecycleNode(executable="detector_lifecycle", condition=IfCondition(lifecycle), **common),
        Node(package="rviz2", executable="rviz2", name="rviz2", output="screen",
             arguments=["-d", PathJoinSubstitution([FindPackageShare(PACKAGE), "rviz", "detector.rviz"])],
             condition=IfCondition(LaunchConfiguration("rviz"))),
    ])

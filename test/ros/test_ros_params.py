"""Parameters from config/detector.yaml, invalid values refused at start-up and at run time; lifecycle."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from perspectivenet_ros import params as parameters
from perspectivenet_ros.detector_node import DetectorNode
from perspectivenet_ros.lifecycle_node import LifecycleDetectorNode
from perspectivenet_ros.main import EXIT_BAD_PARAMETER, run
from perspectivenet_ros.testing import Camera, wait_for
from test_ros_detector import K, assert_markers_match, scene

CONFIG = Path(__file__).resolve().parents[2] / "config" / "detector.yaml"


def test_yaml_lists_every_parameter_with_its_default(graph, predictor):
    values = yaml.safe_load(CONFIG.read_text())["/**"]["ros__parameters"]
    declared = {f.name for f in dataclasses.fields(parameters.DetectorParams)}
    assert set(values) == declared - {"class_filter"}  # class_filter: unset = every class
    node = graph.add(DetectorNode(predictor, context=graph.context,
                                  cli_args=["--ros-args", "--params-file", str(CONFIG),
                                            "-p", "score_threshold:=0.25", "-p", "class_filter:=[chair, sofa]"]))
    expected = dataclasses.replace(parameters.DetectorParams(), score_threshold=0.25, class_filter=["chair", "sofa"])
    assert node.core.params == expected
    assert predictor.score_threshold == pytest.approx(0.25)
    description = node.describe_parameter("score_threshold")
    assert description.floating_point_range[0].to_value == 1.0 and "score" in description.description
    assert node.describe_parameter("max_detections").integer_range[0].from_value == 1


@pytest.mark.parametrize("name, value", [
    ("score_threshold", 1.5), ("score_threshold", "high"), ("device", "tpu"), ("gravity_source", "gyro"),
    ("class_filter", ["chair", "unicorn"]), ("max_detections", 0), ("nms_iou", 0.0), ("input_short_side", 8),
    ("overlay", "sometimes"), ("input_reliability", "maybe"), ("pitch_deg", 120.0),
])
def test_invalid_start_up_values_are_refused_naming_the_parameter(graph, predictor, name, value):
    with pytest.raises(parameters.ParameterError, match=name):
        DetectorNode(predictor, context=graph.context, parameter_overrides=[Parameter(name, value=value)])


def test_main_exits_non_zero_on_a_bad_parameter(capsys):
    code = run(DetectorNode, ["detector", "--ros-args", "-p", "rectify:=sideways"])
    assert code == EXIT_BAD_PARAMETER
    assert "'rectify'" in capsys.readouterr().err


def test_run_time_changes_are_validated(graph, predictor):
    node = graph.detector(predictor)
    for name, value in (("score_threshold", 2.0), ("gravity_source", "gyro"), ("class_filter", ["unicorn"]),
                        ("nms_iou", 0.0), ("rectify", "sometimes")):
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason, (name, result.reason)
    result = node.set_parameters([Parameter("device", value="cuda")])[0]  # read-only: needs a restart
    assert not result.successful and "read-only" in result.reason
    assert node.set_parameters([Parameter("score_threshold", value=0.75)])[0].successful
    assert node.core.params.score_threshold == 0.75 and predictor.score_threshold == pytest.approx(0.75)
    assert node.set_parameters([Parameter("class_filter", value=["chair"])])[0].successful
    assert node.core.params.class_filter == ["chair"]
    predictor.score_threshold = 0.0


def test_lifecycle_transitions(graph, tiny_checkpoint, predictor):
    node = graph.add(LifecycleDetectorNode(
        context=graph.context, parameter_overrides=[
            Parameter("model_path", value=str(tiny_checkpoint)), Parameter("score_threshold", value=0.0),
            Parameter("max_detections", value=20), Parameter("input_reliability", value="reliable"),
            Parameter("gravity_source", value="fixed"), Parameter("pitch_deg", value=5.729577951308232)]))
    io = graph.io
    assert node.core.predictor is None and io.count_subscribers("/image") == 0
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.core.predictor is not None  # configure loaded the model from model_path
    wait_for(lambda: io.count_publishers("/perspectivenet/markers") == 1, what="the markers publisher")
    assert io.count_subscribers("/image") == 0

    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    markers, hdr = camera.send_rgb(rgb, K)
    assert_markers_match(markers, predictor.predict(rgb, K, 0.1, 0.0), hdr)

    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    wait_for(lambda: io.count_subscribers("/image") == 0, what="the image subscription to go")
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node.core.predictor is None
    wait_for(lambda: io.count_publishers("/perspectivenet/markers") == 0, what="the markers publisher to go")

    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS  # and around again
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    camera.wait_connected()
    markers, hdr = camera.send_rgb(rgb, K)
    assert_markers_match(markers, predictor.predict(rgb, K, 0.1, 0.0), hdr)
    assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS


def test_lifecycle_changes_model_path_and_device_between_cleanup_and_configure(graph, tiny_checkpoint, tmp_path):
    import shutil

    import torch

    other = shutil.copy(tiny_checkpoint, tmp_path / "other.safetensors")
    node = graph.add(LifecycleDetectorNode(
        context=graph.context, parameter_overrides=[Parameter("model_path", value=str(tiny_checkpoint)),
                                                    Parameter("gravity_source", value="fixed")]))
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    result = node.set_parameters([Parameter("model_path", value=str(other))])[0]
    assert not result.successful and "unconfigured" in result.reason  # the loaded model stays
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node.set_parameters([Parameter("model_path", value=str(other))])[0].successful
    if not torch.cuda.is_available():
        result = node.set_parameters([Parameter("device", value="cuda")])[0]
        assert not result.successful and "device" in result.reason and "CUDA" in result.reason
    assert node.set_parameters([Parameter("device", value="auto")])[0].successful
    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert Path(node.core.predictor.checkpoint_path) == Path(other)  # configure loaded the new file
    assert node.trigger_shutdown() == TransitionCallbackReturn.SUCCESS


def test_lifecycle_configure_fails_on_a_missing_model(graph, tmp_path):
    node = graph.add(LifecycleDetectorNode(
        context=graph.context, parameter_overrides=[Parameter("model_path", value=str(tmp_path / "none.safetensors"))]))
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert node.core.predictor is None


def _ros2_param_set(node, name: str, text: str):
    """``ros2 param set <node> NAME TEXT``: the CLI turns TEXT into a value with rclpy's own parser."""
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rclpy.parameter import get_parameter_value

    msg = ParameterMsg(name=name, value=get_parameter_value(text))
    return node.set_parameters([Parameter.from_parameter_msg(msg)])[0]


@pytest.mark.parametrize("args, expected", [
    (["-p", "overlay:=on"], {"overlay": "on"}),
    (["-p", "overlay:=off"], {"overlay": "off"}),
    (["-p", "overlay:=auto"], {"overlay": "auto"}),
    (["-p", "overlay:=yes"], {"overlay": "on"}),
    (["-p", "rectify:=off"], {"rectify": "off"}),
    (["-p", "gravity_source:=fixed", "-p", "pitch_deg:=15", "-p", "roll_deg:=-2"],
     {"gravity_source": "fixed", "pitch_deg": 15.0, "roll_deg": -2.0}),
    (["-p", "score_threshold:=1"], {"score_threshold": 1.0}),
    (["-p", "class_filter:=[]"], {"class_filter": []}),
    (["-p", "class_filter:=[chair, sofa]"], {"class_filter": ["chair", "sofa"]}),
    (["-p", "camera_info_tolerance_s:=0"], {"camera_info_tolerance_s": 0.0}),
    (["-p", "input_reliability:=reliable"], {"input_reliability": "reliable"}),
])
def test_command_line_spellings_of_the_readme_parse_as_meant(graph, predictor, args, expected):
    """`-p name:=value` goes through rcl's own YAML parsing: on/off are booleans, 15 an integer."""
    node = graph.add(DetectorNode(predictor, context=graph.context, cli_args=["--ros-args", *args]))
    for name, value in expected.items():
        assert getattr(node.core.params, name) == value and type(getattr(node.core.params, name)) is type(value)


def test_the_readmes_qos_override_spelling_sets_the_imu_subscription(graph, predictor):
    """docs/ros.md: ``-r imu:=/camera/imu -p qos_overrides./camera/imu.subscription.reliability:=reliable``."""
    from rclpy.qos import ReliabilityPolicy

    args = ["--ros-args", "-r", "imu:=/camera/imu", "-p", "gravity_source:=imu",
            "-p", "qos_overrides./camera/imu.subscription.reliability:=reliable"]
    node = graph.add(DetectorNode(predictor, context=graph.context, cli_args=args))
    qos = {sub.topic_name: sub.qos_profile for sub in node.subscriptions}
    assert qos["/camera/imu"].reliability == ReliabilityPolicy.RELIABLE  # default: best effort
    assert qos["/image"].reliability == ReliabilityPolicy.BEST_EFFORT


def test_yaml_file_spellings_parse_as_meant(graph, predictor, tmp_path):
    params = tmp_path / "detector.yaml"
    params.write_text("/**:\n  ros__parameters:\n    overlay: on\n    rectify: off\n    gravity_source: fixed\n"
                      "    pitch_deg: 15\n    class_filter: []\n")
    node = graph.add(DetectorNode(predictor, context=graph.context,
                                  cli_args=["--ros-args", "--params-file", str(params)]))
    p = node.core.params
    assert (p.overlay, p.rectify, p.pitch_deg, p.class_filter) == ("on", "off", 15.0, [])


def test_ros2_param_set_spellings_apply_as_meant(graph, predictor):
    node = graph.detector(predictor, class_filter=["chair"])
    for name, text, value in (("rectify", "off", "off"), ("overlay", "on", "on"), ("overlay", "auto", "auto"),
                              ("pitch_deg", "15", 15.0), ("score_threshold", "0", 0.0), ("class_filter", "[]", []),
                              ("class_filter", "[sofa, chair]", ["sofa", "chair"]), ("rectify", "true", "auto")):
        result = _ros2_param_set(node, name, text)
        assert result.successful, (name, text, result.reason)
        assert getattr(node.core.params, name) == value, (name, text)
    for name, text in (("pitch_deg", "hello"), ("class_filter", "15"), ("overlay", "sometimes"),
                       ("pitch_deg", "true")):
        result = _ros2_param_set(node, name, text)
        assert not result.successful and name in result.reason, (name, text, result.reason)
    predictor.score_threshold = 0.0

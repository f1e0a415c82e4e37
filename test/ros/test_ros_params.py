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
from ros_harness import Camera, wait_for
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


def test_lifecycle_configure_fails_on_a_missing_model(graph, tmp_path):
    node = graph.add(LifecycleDetectorNode(
        context=graph.context, parameter_overrides=[Parameter("model_path", value=str(tmp_path / "none.safetensors"))]))
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert node.core.predictor is None

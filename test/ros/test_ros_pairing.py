"""Each input with its own QoS; an image paired with the CameraInfo and Imu nearest to it in stamp."""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu

from perspectivenet_core.geometry import gravity_from_pitch_roll
from perspectivenet_core.data.bag_messages import BadInputError
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.inputs import StampedBuffer, inputs_ready, paired_inputs
from perspectivenet_ros.params import DetectorParams
from perspectivenet_ros.testing import Camera, camera_info, header, imu, wait_for
from test_ros_detector import H, K, W, assert_markers_match, scene

BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
S = 1_000_000_000


def test_stamped_buffer_pairs_by_nearest_stamp_not_arrival():
    cameras, imus = StampedBuffer(30), StampedBuffer(500)
    for stamp, name in ((10 * S, "a"), (12 * S, "c"), (11 * S, "b")):  # out of order, as best effort may
        cameras.add(stamp, name)
    params = DetectorParams(camera_info_tolerance_s=0.5)
    assert paired_inputs(11 * S + 100, cameras, imus, params) == ("b", None)
    assert paired_inputs(12 * S - 1, cameras, imus, params)[0] == "c"  # though "b" arrived last
    with pytest.raises(BadInputError) as error:
        paired_inputs(14 * S, cameras, imus, params)
    assert error.value.kind == "stale_camera_info" and "2.000 s away" in str(error.value)
    assert paired_inputs(14 * S, cameras, imus, DetectorParams(camera_info_tolerance_s=0.0))[0] == "b"  # latest
    assert inputs_ready(12 * S, cameras, imus, params) and not inputs_ready(12 * S + 1, cameras, imus, params)

    imu_params = DetectorParams(gravity_source="imu")
    for k in range(5):
        imus.add(10 * S + k * S // 100, f"imu{k}")  # 100 Hz
    assert paired_inputs(10 * S + 31 * S // 1000, cameras, imus, imu_params)[1] == "imu3"
    assert not inputs_ready(10 * S + 41 * S // 1000, cameras, imus, imu_params)  # a nearer Imu may follow
    with pytest.raises(BadInputError) as error:
        paired_inputs(10 * S, StampedBuffer(3), imus, imu_params)
    assert error.value.kind == "no_camera_info"
    bad = BadInputError("K is bad", "bad_camera_info")
    cameras.add(13 * S, bad)
    with pytest.raises(BadInputError) as error:
        paired_inputs(13 * S, cameras, imus, params)
    assert (str(error.value), error.value.kind) == ("K is bad", "bad_camera_info")


def test_image_takes_the_camera_info_of_its_own_stamp(graph, predictor):
    """A newer CameraInfo (other intrinsics) arriving before the image's worker runs is not used for it."""
    graph.detector(predictor, gravity_source="fixed", pitch_deg=5.729577951308232)
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    K_next = K.copy()
    K_next[0, 0] = K_next[1, 1] = 140.0
    hdr, later = header(graph.next_stamp()), header(graph.next_stamp())
    camera.info.publish(camera_info(K, W, H, hdr))
    camera.info.publish(camera_info(K_next, W, H, later))  # latest on arrival, 0.1 s after the image
    markers = camera.send(rgb_to_image(rgb, hdr))
    assert_markers_match(markers, predictor.predict(rgb, K, 0.1, 0.0), hdr)
    markers = camera.send(rgb_to_image(rgb, later))
    assert_markers_match(markers, predictor.predict(rgb, K_next, 0.1, 0.0), later)


def test_reliable_inputs_and_a_best_effort_imu_at_its_own_rate(graph, predictor):
    """input_reliability reliable no longer makes a best-effort IMU incompatible; Imu nearest in stamp."""
    node = graph.detector(predictor, gravity_source="imu", input_reliability="reliable")
    camera = Camera(graph)
    imu_pub = graph.publisher(Imu, "imu", BEST_EFFORT)  # a sensor-data IMU driver
    wait_for(lambda: imu_pub.get_subscription_count() > 0, what="the imu subscription")
    camera.wait_connected(imu=True)
    rgb = scene()
    t0 = graph.next_stamp()
    angles = [(0.02 * k, -0.01 * k) for k in range(11)]  # the camera tilting, one sample per 10 ms
    for k, (pitch, roll) in enumerate(angles):
        imu_pub.publish(imu(-9.81 * gravity_from_pitch_roll(np.array(pitch), np.array(roll)),
                            header(t0 + k * 10_000_000)))
    wait_for(lambda: node.core.imus_received >= len(angles), what="the Imu samples")
    hdr = header(t0 + 52_000_000)  # nearest sample: k = 5
    markers = camera.send(rgb_to_image(rgb, hdr), camera_info(K, W, H, hdr))
    pitch, roll = angles[5]
    assert_markers_match(markers, predictor.predict(rgb, K, pitch=pitch, roll=roll), hdr)
    assert node.stats.snapshot()["frames_skipped"] == {}


def test_per_topic_qos_overrides_and_no_imu_unless_imu(graph, predictor):
    """ROS 2's qos_overrides parameters set one input's QoS; the imu topic is not subscribed for fixed."""
    node = graph.detector(predictor, gravity_source="fixed")
    Camera(graph).wait_connected()
    assert graph.io.count_subscribers("/imu") == 0
    policy = {sub.topic_name: sub.qos_profile.reliability for sub in node.subscriptions}
    assert policy == {"/image": ReliabilityPolicy.RELIABLE, "/camera_info": ReliabilityPolicy.RELIABLE}
    graph.remove(node)

    from perspectivenet_ros.detector_node import DetectorNode

    overrides = [Parameter("gravity_source", value="imu"), Parameter("input_reliability", value="best_effort"),
                 Parameter("qos_overrides./imu.subscription.reliability", value="reliable"),
                 Parameter("qos_overrides./imu.subscription.depth", value=200)]
    node = graph.add(DetectorNode(predictor, context=graph.context, parameter_overrides=overrides))
    qos = {sub.topic_name: sub.qos_profile for sub in node.subscriptions}
    assert qos["/imu"].reliability == ReliabilityPolicy.RELIABLE and qos["/imu"].depth == 200
    assert qos["/image"].reliability == ReliabilityPolicy.BEST_EFFORT and qos["/image"].depth == 1
    assert qos["/camera_info"].depth == 10
    assert math.isclose(node.core.params.camera_info_tolerance_s, 0.5)

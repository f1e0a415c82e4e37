"""The node's structured outputs: ~/detections (Detection3DArray), ~/detections_2d, the latched ~/label_info.

- received by an rclpy subscriber in another process, their values equal the Predictor's detections of
  the same frames (class, score, centre, size, yaw to 1e-6) and the markers';
- LabelInfo is latched (a late subscriber gets it) and republished when the score threshold changes;
- the direct replay records them, rosbags reads them back with every field, and the evaluation reads
  ``~/detections`` with the same figures as the markers;
- without vision_msgs the node still answers with markers and says once why ``~/detections`` is off.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

vision_msgs = pytest.importorskip("vision_msgs.msg", reason="vision_msgs is not built here (make venv builds it)")

from perspectivenet_core.data.bag_messages import stamp_ns  # noqa: E402
from perspectivenet_ros.detection_msgs import boxes_from_detections  # noqa: E402
from perspectivenet_ros.detector_node import LABEL_INFO_QOS  # noqa: E402
from perspectivenet_ros.markers import boxes_from_markers  # noqa: E402
from perspectivenet_ros.testing import Camera, child_env, wait_for  # noqa: E402
from test_ros_detector import K, scene  # noqa: E402

PITCH_DEG = 5.729577951308232  # 0.1 rad
FRAMES = 3
REPO = Path(__file__).resolve().parents[2]


def _sample_frames(n: int):
    from itertools import islice

    from perspectivenet_core.data.bag import read_bag

    return list(islice(read_bag(REPO / "data" / "sample_bag"), n))


LISTENER = textwrap.dedent("""
    import json, sys, threading
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from vision_msgs.msg import Detection2DArray, Detection3DArray, LabelInfo

    rclpy.init()
    node = Node("detections_listener")
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    lock = threading.Lock()

    def out(kind, msg, body):
        with lock:
            print(json.dumps({"kind": kind, "stamp": msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                              "frame_id": msg.header.frame_id, **body}), flush=True)

    def pose(p):
        return [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
                p.orientation.w]

    node.create_subscription(Detection3DArray, "/perspectivenet/detections", lambda m: out("3d", m, {"detections": [
        {"class_id": d.results[0].hypothesis.class_id, "score": d.results[0].hypothesis.score,
         "center": pose(d.bbox.center), "size": [d.bbox.size.x, d.bbox.size.y, d.bbox.size.z],
         "result_pose": pose(d.results[0].pose.pose), "covariance": list(d.results[0].pose.covariance), "id": d.id,
         "header_stamp": d.header.stamp.sec * 10**9 + d.header.stamp.nanosec, "n_results": len(d.results)}
        for d in m.detections]}), reliable)
    node.create_subscription(Detection2DArray, "/perspectivenet/detections_2d", lambda m: out("2d", m, {"boxes": [
        [d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.size_x, d.bbox.size_y, d.bbox.center.theta,
         d.results[0].hypothesis.class_id] for d in m.detections]}), reliable)
    node.create_subscription(LabelInfo, "/perspectivenet/label_info", lambda m: out("labels", m, {
        "threshold": m.threshold, "class_map": [[c.class_id, c.class_name] for c in m.class_map]}), latched)
    print(json.dumps({"kind": "ready"}), flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
""")


@pytest.mark.slow
def test_another_process_receives_the_predictors_detections(graph, tiny_checkpoint):
    from perspectivenet_core.predictor import Predictor

    predictor = Predictor.from_checkpoint(tiny_checkpoint)  # its own: the node sets its threshold
    node = graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH_DEG)
    camera = Camera(graph)
    camera.wait_connected()
    listener = subprocess.Popen([sys.executable, "-c", LISTENER], env=child_env(), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    try:
        assert json.loads(listener.stdout.readline())["kind"] == "ready"
        wait_for(lambda: graph.io.count_subscribers("/perspectivenet/detections") > 0
                 and graph.io.count_subscribers("/perspectivenet/label_info") > 0, 90.0, "the listener")
        sent = []
        for rec in _sample_frames(FRAMES):  # the sample bag's frames (640×480 SynthRooms test scenes)
            markers, hdr = camera.send_rgb(rec.image, rec.K)
            sent.append((stamp_ns(hdr), predictor.predict(rec.image, rec.K, pitch=0.1, roll=0.0), markers))
        assert node.set_parameters([Parameter("score_threshold", value=0.25)])[0].successful
        wait_for(lambda: node.core._label_info_sent is not None and node.core._label_info_sent[1] == 0.25,
                 what="the new LabelInfo")
        rgb = scene()
        _, hdr = camera.send_rgb(rgb, K)
    finally:
        import time

        time.sleep(1.0)  # the last messages reach the listener
        listener.send_signal(signal.SIGINT)
        lines = [json.loads(line) for line in listener.communicate(timeout=30)[0].splitlines()
                 if line.startswith("{")]
    got3 = {m["stamp"]: m for m in lines if m["kind"] == "3d"}
    got2 = {m["stamp"]: m for m in lines if m["kind"] == "2d"}
    labels = [m for m in lines if m["kind"] == "labels"]
    assert [m["threshold"] for m in labels] == pytest.approx([0.0, 0.25])  # latched, then the new threshold
    assert labels[0]["class_map"] == [[i, n] for i, n in enumerate(predictor.class_names)]
    for stamp, expected, markers in sent:
        msg3, msg2 = got3[stamp], got2[stamp]
        assert msg3["frame_id"] == msg2["frame_id"] == "camera_optical_frame" and len(expected) == 20
        dets = msg3["detections"]
        assert [d["class_id"] for d in dets] == list(expected.class_names)
        np.testing.assert_allclose([d["score"] for d in dets], expected.scores, atol=1e-6)
        assert all(d["id"] == "" and d["n_results"] == 1 and d["header_stamp"] == stamp for d in dets)
        assert all(d["result_pose"] == d["center"] and not any(d["covariance"]) for d in dets)
        rebuilt = _Array(dets)
        boxes, names, _, pitch, roll = boxes_from_detections(rebuilt)
        np.testing.assert_allclose(boxes, expected.boxes3d, atol=1e-6)  # centre, size, yaw
        assert pitch == pytest.approx(0.1, abs=1e-6) and roll == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(boxes, boxes_from_markers(markers)[0], atol=1e-6)  # as the markers say
        b = np.array([r[:4] for r in msg2["boxes"]])
        np.testing.assert_allclose(np.c_[b[:, :2] - b[:, 2:] / 2, b[:, :2] + b[:, 2:] / 2], expected.boxes2d,
                                   atol=1e-4)
        assert [r[5] for r in msg2["boxes"]] == list(expected.class_names) and all(r[4] == 0 for r in msg2["boxes"])
    assert len(got3[stamp_ns(hdr)]["detections"]) <= 20


class _Array:
    """The listener's JSON of a Detection3DArray, shaped as the message (for boxes_from_detections)."""

    def __init__(self, dets: list[dict]) -> None:
        from types import SimpleNamespace as N

        def pose(v):
            return N(position=N(x=v[0], y=v[1], z=v[2]), orientation=N(x=v[3], y=v[4], z=v[5], w=v[6]))

        self.detections = [N(bbox=N(center=pose(d["center"]), size=N(x=d["size"][0], y=d["size"][1], z=d["size"][2])),
                             results=[N(hypothesis=N(class_id=d["class_id"], score=d["score"]))]) for d in dets]


@pytest.mark.slow
def test_the_direct_replay_records_them_and_the_evaluation_reads_them(tmp_path, tiny_checkpoint):
    from perspectivenet_core.data.bag import iter_messages
    from perspectivenet_core.predictor import Predictor
    from perspectivenet_ros.recorder import evaluate_bag
    from perspectivenet_ros.runners import DETECTIONS_2D_TOPIC, DETECTIONS_TOPIC, LABEL_INFO_TOPIC, MARKERS_TOPIC
    from test_ros_replay import run_replay, synth_bag

    bag = synth_bag(tmp_path / "in", FRAMES)
    out = tmp_path / "out"
    run_replay(bag, out, Predictor.from_checkpoint(tiny_checkpoint), "--through", "direct", "--fast", "--no-overlay")
    found: dict[str, list] = {}
    for topic, msgtype, _, msg in iter_messages(out):  # rosbags, with the bag's own definitions
        found.setdefault(topic, []).append((msgtype, msg))
    assert [t for t, _ in found[DETECTIONS_TOPIC]] == ["vision_msgs/msg/Detection3DArray"] * FRAMES
    assert len(found[DETECTIONS_2D_TOPIC]) == FRAMES and len(found[LABEL_INFO_TOPIC]) == 1
    for (_, d3), (_, markers) in zip(found[DETECTIONS_TOPIC], found[MARKERS_TOPIC]):
        assert len(d3.detections) == 20 and d3.detections[0].results[0].hypothesis.class_id
        np.testing.assert_allclose(boxes_from_detections(d3)[0], boxes_from_markers(markers)[0], atol=1e-9)
    labels = found[LABEL_INFO_TOPIC][0][1]
    assert labels.threshold == 0.0 and len(labels.class_map) == 30
    via_detections, _ = evaluate_bag(out, MARKERS_TOPIC, tmp_path / "e1", plots=False,
                                     detections_topic=DETECTIONS_TOPIC)
    via_markers, _ = evaluate_bag(out, MARKERS_TOPIC, tmp_path / "e2", plots=False)
    assert via_detections["replay"]["detections_topic"] == DETECTIONS_TOPIC
    assert via_markers["replay"]["detections_topic"] == MARKERS_TOPIC
    assert via_detections["main"] == via_markers["main"] and via_detections["counts"] == via_markers["counts"]
    from mcap_ros2.reader import read_ros2_messages

    with next(out.glob("*.mcap")).open("rb") as stream:  # Foxglove's reader: the schema is in the file
        decoded = [m.ros_msg for m in read_ros2_messages(stream, topics=[DETECTIONS_TOPIC])]
    assert len(decoded) == FRAMES and decoded[0].detections[0].bbox.size.x > 0


NO_VISION = textwrap.dedent("""
    import sys
    sys.modules["vision_msgs"] = None  # as on a machine without it: import vision_msgs fails
    from perspectivenet_core.predictor import Predictor
    from perspectivenet_ros.detector_node import DetectorNode
    from perspectivenet_ros.main import run

    predictor = Predictor.from_checkpoint(sys.argv[1])
    raise SystemExit(run(lambda: DetectorNode(predictor, inference_thread=False), sys.argv[2:]))
""")


@pytest.mark.slow
def test_without_vision_msgs_the_node_publishes_markers_and_says_why_once(graph, tiny_checkpoint):
    child = subprocess.Popen([sys.executable, "-c", NO_VISION, str(tiny_checkpoint), "--ros-args", "-p",
                              "gravity_source:=fixed", "-p", "input_reliability:=reliable", "-p",
                              "score_threshold:=0.0"], env=child_env(), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        camera = Camera(graph)
        wait_for(lambda: (camera.image.get_subscription_count() > 0 and camera.info.get_subscription_count() > 0
                          and graph.io.count_publishers(camera.markers_topic) > 0) or child.poll() is not None,
                 90.0, "the detector process's topics")
        assert child.poll() is None
        markers, _ = camera.send_rgb(scene(), K)
        assert len(markers.markers) > 1
        assert graph.io.count_publishers("/perspectivenet/detections") == 0
    finally:
        child.send_signal(signal.SIGINT)
        output = child.communicate(timeout=30)[0]
    assert child.returncode == 0, output
    off = [line for line in output.splitlines() if "~/detections" in line and "are off" in line]
    assert len(off) == 1 and "vision_msgs is not importable" in off[0], output


def test_label_info_is_latched():
    from rclpy.qos import DurabilityPolicy

    assert LABEL_INFO_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL and LABEL_INFO_QOS.depth == 1


@pytest.mark.parametrize("n", [0, 1, 7])
def test_the_serialized_arrays_are_the_rclpy_messages(n):
    """The node publishes the arrays' CDR written directly; they deserialize to detection_arrays' messages."""
    from rclpy.serialization import deserialize_message, serialize_message

    from perspectivenet_ros.detection_msgs import detection_arrays, detection_arrays_cdr
    from perspectivenet_ros.testing import header
    from test_empty_frames import detections

    d = detections(n, seed=n)
    hdr = header(1_700_000_000_123_456_789, "cam_frame")
    objects = detection_arrays(d, hdr)
    raw = detection_arrays_cdr(d, hdr.stamp.sec, hdr.stamp.nanosec, hdr.frame_id)
    for msg, data, cls in zip(objects, raw, (vision_msgs.Detection3DArray, vision_msgs.Detection2DArray)):
        assert deserialize_message(data, cls) == msg and len(data) == len(serialize_message(msg))

"""A frame with no detection is a normal frame; the node's error path cannot end it.

- every per-detection step (Detections' methods, marker fields, CDR writer, overlay, marker parsing)
  on 0, 1 and many detections, some of them non-finite;
- the live node answers a frame it finds nothing in with a MarkerArray holding only the DELETEALL
  marker and an overlay without boxes, and counts it as processed;
- the replay's direct runner records the same and the evaluation counts the frame;
- the ``detector`` executable in another process, sent a frame that warns, one that fails inside
  the node, one that warns again and a good one, stays alive, answers the good frame and logs each
  problem once (rclpy refuses a log call site whose severity changes between calls).
"""
from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given, settings, strategies as st
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.data.bag_messages import stamp_ns
from perspectivenet_core.data.markers import DELETEALL, count_detections
from perspectivenet_core.predictor import Detections
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.marker_cdr import marker_array_cdr
from perspectivenet_ros.markers import boxes_from_markers, detection_fields, detections_to_markers
from perspectivenet_ros.overlay import draw_overlay
from perspectivenet_ros.testing import Camera, camera_info, child_env, header, wait_for
from test_ros_detector import H, K, W, assert_markers_match, scene

PITCH_DEG = 5.729577951308232  # 0.1 rad


def detections(n: int, non_finite: tuple[int, ...] = (), seed: int = 0) -> Detections:
    """``n`` plausible detections, sorted by score, with NaN in one number of each index in ``non_finite``."""
    rng = np.random.default_rng(seed)
    ids = rng.integers(0, len(CLASSES), n)
    x1, y1 = rng.uniform(0, W / 2, n), rng.uniform(0, H / 2, n)
    boxes2d = np.stack([x1, y1, x1 + rng.uniform(4, W / 2, n), y1 + rng.uniform(4, H / 2, n)], 1)
    centre = np.stack([rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n), rng.uniform(2, 6, n)], 1)
    boxes3d = np.concatenate([centre, rng.uniform(0.3, 1.5, (n, 3)), rng.uniform(-np.pi, np.pi, (n, 1))], 1)
    corners = centre[:, None] + rng.uniform(-0.5, 0.5, (n, 8, 3))
    d = Detections(class_ids=ids.astype(np.int64), class_names=[CLASSES[i] for i in ids],
                   scores=np.sort(rng.uniform(0.05, 1.0, n))[::-1].astype(np.float32),
                   boxes2d=boxes2d.astype(np.float32), points=rng.uniform(0, W, (n, 9, 2)).astype(np.float32),
                   boxes3d=boxes3d.astype(np.float32), corners_cam=corners.astype(np.float32), pitch=0.1, roll=0.0)
    for i in non_finite:
        d.points[i, 3, 1] = np.nan
    return d


@settings(max_examples=25, deadline=None, derandomize=True)
@given(n=st.integers(0, 6), data=st.data())
def test_every_detections_step_handles_any_count_zero_included(n, data):
    bad = tuple(sorted(data.draw(st.sets(st.integers(0, n - 1), max_size=n)))) if n else ()
    d = detections(n, bad)
    assert len(d) == n
    finite = d.finite()
    assert finite.shape == (n,) and finite.dtype == bool
    assert [i for i in range(n) if not finite[i]] == list(bad)
    kept = d.select(finite)
    assert len(kept) == n - len(bad) and np.isfinite(kept.points).all()
    assert len(d.select(np.arange(n)[::-1])) == n and len(d.select(np.zeros(0, np.int64))) == 0
    assert len(kept.of_classes([])) == len(kept)
    wanted = data.draw(st.lists(st.sampled_from(CLASSES), min_size=1, max_size=3))  # (empty: all classes)
    assert len(kept.of_classes(wanted)) == sum(name in wanted for name in kept.class_names)
    no_camera = Detections(**{**vars(d), "pitch": float("nan")})
    assert no_camera.finite().shape == (n,) and not no_camera.finite().any()

    k = len(kept)
    hdr = header(1_000_000_123)
    msg = deserialize_message(marker_array_cdr(detection_fields(kept), 1, 123, "cam"), MarkerArray)
    objects = detections_to_markers(kept, hdr)
    for markers in (msg, objects):  # the node's CDR bytes and the rclpy-object path agree on the layout
        assert markers.markers[0].action == DELETEALL and len(markers.markers) == 1 + 4 * k
        assert count_detections(markers) == k
        boxes, names, scores, _, _ = boxes_from_markers(markers)
        assert boxes.shape == (k, 7) and names == kept.class_names and scores.shape == (k,)
    rgb = scene()
    drawn = draw_overlay(rgb, kept)
    assert drawn.shape == rgb.shape
    assert (drawn == rgb).all() == (k == 0)  # nothing drawn on a frame without detections


def _deleteall_only(markers: MarkerArray, hdr) -> None:
    assert [m.action for m in markers.markers] == [DELETEALL]
    assert markers.markers[0].header.stamp == hdr.stamp and markers.markers[0].header.frame_id == hdr.frame_id


def test_live_node_answers_zero_one_and_many_detections(graph, predictor):
    node = graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH_DEG, overlay="on")
    camera = Camera(graph)
    overlays = graph.subscribe(Image, "/perspectivenet/overlay")
    camera.wait_connected()
    rgb = scene()
    expected = predictor.predict(rgb, K, 0.1, 0.0)
    assert len(expected) == 20
    # 0 detections: a threshold no score reaches (the node's own parameter, as a user sets it)
    for threshold, count in ((1.0, 0), (0.0, 20)):
        assert node.set_parameters([Parameter("score_threshold", value=threshold)])[0].successful
        for max_detections in ((1, 20) if count else (20,)):
            assert node.set_parameters([Parameter("max_detections", value=max_detections)])[0].successful
            markers, hdr = camera.send_rgb(rgb, K)
            if count == 0:
                _deleteall_only(markers, hdr)
            else:
                assert_markers_match(markers, expected.select(np.arange(max_detections)), hdr)
            overlay = wait_for(lambda: overlays.by_stamp(stamp_ns(hdr)), what="the overlay")
            drawn = np.frombuffer(bytes(overlay.data), np.uint8).reshape(H, W, 3)
            assert (drawn == rgb).all() == (count == 0)
    stats = node.stats.snapshot()
    assert stats["frames_processed"] == 3 and stats["frames_skipped"] == {} and stats["reports_failed"] == 0


def test_replay_direct_runner_records_and_evaluates_empty_frames(tmp_path, tiny_checkpoint):
    from perspectivenet_core.predictor import Predictor
    from perspectivenet_ros.recorder import evaluate_bag
    from perspectivenet_ros.replay import MARKERS_TOPIC
    from test_ros_replay import FRAMES, outputs, run_replay, synth_bag

    bag = synth_bag(tmp_path / "in", FRAMES)
    out = tmp_path / "out"
    predictor = Predictor.from_checkpoint(tiny_checkpoint)  # its own: the replay sets the options' threshold on it
    summary = run_replay(bag, out, predictor, "--through", "direct", "--fast", "--no-overlay",
                         "--score-threshold", "1.0")
    assert summary["frames_answered"] == FRAMES and summary["detections"] == 0, summary
    markers = outputs(out)[MARKERS_TOPIC]
    assert len(markers) == FRAMES and all([m.action for m in msg.markers] == [DELETEALL] for msg in markers)
    report, _ = evaluate_bag(out, MARKERS_TOPIC, tmp_path / "eval", plots=False)
    assert report["replay"]["frames"] == report["replay"]["frames_with_detections"] == FRAMES


CHILD = textwrap.dedent("""
    import sys
    from perspectivenet_core.predictor import Predictor
    from perspectivenet_ros.detector_node import DetectorNode
    from perspectivenet_ros.main import run

    predictor = Predictor.from_checkpoint(sys.argv[1], score_threshold=0.0, max_detections=20)
    predict = predictor.predict

    def failing_on_white(rgb, K, **kwargs):  # a failure inside the node, not bad input
        if rgb.min() == 255:
            raise IndexError("injected failure on a white frame")
        return predict(rgb, K, **kwargs)

    predictor.predict = failing_on_white
    raise SystemExit(run(lambda: DetectorNode(predictor, inference_thread=False), sys.argv[2:]))
""")


def test_detector_process_survives_warning_error_warning_and_answers(graph, tiny_checkpoint):
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tiny_checkpoint), "--ros-args", "-p", "gravity_source:=fixed",
         "-p", f"pitch_deg:={PITCH_DEG}", "-p", "input_reliability:=reliable", "-p", "warn_throttle_s:=0.0",
         "-p", "score_threshold:=0.0", "-p", "max_detections:=20", "-p", "diagnostics_period_s:=0.05"],
        env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        camera = Camera(graph)
        diagnostics = graph.subscribe(DiagnosticArray, "/diagnostics")
        wait_for(lambda: (camera.image.get_subscription_count() > 0 and camera.info.get_subscription_count() > 0
                          and graph.io.count_publishers(camera.markers_topic) > 0) or child.poll() is not None,
                 90.0, "the detector process's topics")
        assert child.poll() is None, "the detector exited at start-up"
        rgb = scene()

        def send(image, info_frame: str = "camera_optical_frame", wait: bool = False):
            hdr = header(graph.next_stamp())
            msg = rgb_to_image(image, hdr)
            info = camera_info(K, W, H, header(stamp_ns(hdr), info_frame))
            return camera.send(msg, info, wait=wait), hdr

        def skips(kind: str) -> int:
            for msg in reversed(list(diagnostics.messages)):
                values = {kv.key: kv.value for kv in msg.status[0].values}
                return int(values.get(f"skipped_{kind}", 0))
            return 0

        # 1. a warning: an encoding the node does not read (skipped)
        hdr = header(graph.next_stamp())
        bad = rgb_to_image(rgb, hdr)
        bad.encoding = "yuv422"
        camera.send(bad, camera_info(K, W, H, hdr), wait=False)
        wait_for(lambda: skips("bad_encoding") == 1, what="the bad encoding to be counted")
        # 2. an error inside the node (the predictor raises): logged as an error, no markers
        send(np.full((H, W, 3), 255, np.uint8))
        wait_for(lambda: skips("internal_error") == 1 or child.poll() is not None, what="the internal error")
        # 3. a warning on a frame that is answered: CameraInfo of another frame_id
        warned, _ = send(rgb, info_frame="other_frame", wait=True)
        # 4. a good frame
        markers, hdr = send(rgb, wait=True)
        assert markers is not None and len(markers.markers) == 1 + 4 * 20
        assert warned is not None
        assert child.poll() is None, "the detector process died"
    finally:
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
        output = child.communicate(timeout=30)[0]
    assert child.returncode == 0, output
    assert "Logger severity cannot be changed" not in output and "Traceback" not in output, output
    lines = output.splitlines()
    for needle in ("'bad_encoding'", "frame failed: IndexError: injected failure on a white frame",
                   "CameraInfo frame_id 'other_frame' differs"):
        assert sum(needle in line for line in lines) == 1, (needle, output)
    assert any("[ERROR]" in line and "injected failure" in line for line in lines), output

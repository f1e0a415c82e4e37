"""perspectivenet-replay end to end on SynthRooms bags: node and direct, --eval, bad inputs, interruption."""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from perspectivenet_core.data.bag import TOPIC_IMAGE, TOPIC_MARKERS, BagError, iter_messages, read_bag, write_bag
from perspectivenet_core.data.synth import SynthConfig, generate
from perspectivenet_core.data.bag_messages import image_from_msg
from perspectivenet_ros.markers import boxes_from_markers
from perspectivenet_ros.recorder import evaluate_bag
from perspectivenet_ros.replay import (
    EXIT_ERROR, EXIT_INTERRUPTED, MARKERS_TOPIC, ReplayOptions, build_parser, main, replay,
)
from perspectivenet_ros.testing import stamp_of, wait_for

OVERLAY_TOPIC = "/perspectivenet/overlay"
FRAMES, SIZE = 5, (160, 120)
REPO = Path(__file__).resolve().parents[2]


def synth_bag(path: Path, n: int, seed: int = 0, **kwargs) -> Path:
    return write_bag(path, generate(n, seed, SynthConfig(size=SIZE), 1), **kwargs)


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    return synth_bag(tmp_path_factory.mktemp("bags") / "synth", FRAMES)


def run_replay(bag_path: Path, out: Path, predictor, *options: str) -> dict:
    args = build_parser().parse_args([str(bag_path), "--out", str(out), "--score-threshold", "0",
                                      "--max-detections", "20", *options])
    return replay(bag_path, out, ReplayOptions.from_args(args), predictor=predictor)


def outputs(path: Path) -> dict[str, list]:
    found: dict[str, list] = {}
    for topic, _, _, msg in iter_messages(path):
        found.setdefault(topic, []).append(msg)
    return found


@pytest.mark.slow
def test_node_replay_records_the_predictors_boxes_per_frame(bag, tmp_path, predictor):
    out = tmp_path / "node_out"
    summary = run_replay(bag, out, predictor, "--fast")
    assert summary["frames_with_markers"] == FRAMES and summary["frames_timed_out"] == 0
    assert (out / "metadata.yaml").is_file()
    import yaml

    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in info["topics_with_message_count"]}
    for topic in (MARKERS_TOPIC, OVERLAY_TOPIC):  # what the node offers, for ros2 bag play
        assert [(q["reliability"], q["durability"], q["history"], q["depth"]) for q in qos[topic]] == [
            ("reliable", "volatile", "keep_last", 5)], qos[topic]
    from perspectivenet_core.data.bag import offered_qos

    assert offered_qos(out)[MARKERS_TOPIC][0].depth == 5  # and read back through rosbags
    found = outputs(out)
    records = list(read_bag(bag))
    assert len(found[MARKERS_TOPIC]) == len(found[OVERLAY_TOPIC]) == FRAMES
    for topic in ("/camera/camera_info", "/imu/data", TOPIC_IMAGE, TOPIC_MARKERS):
        assert len(found[topic]) == FRAMES, topic  # the input topics are copied
    markers_by_stamp = {stamp_of(m): m for m in found[MARKERS_TOPIC]}
    overlays = {stamp_of(m): m for m in found[OVERLAY_TOPIC]}
    for image, rec in zip(found[TOPIC_IMAGE], records):
        stamp = stamp_of(image)
        markers = markers_by_stamp[stamp]
        assert all(m.header.frame_id == image.header.frame_id for m in markers.markers)
        expected = predictor.predict(rec.image, rec.K, pitch=rec.pitch, roll=rec.roll)  # gravity: the bag's Imu
        boxes, names, scores, _, _ = boxes_from_markers(markers)
        assert len(expected) > 0 and names == expected.class_names
        np.testing.assert_allclose(boxes, expected.boxes3d, atol=1e-5)
        overlay = overlays[stamp]
        assert (overlay.encoding, overlay.width, overlay.height) == ("rgb8", *SIZE)
        assert image_from_msg(overlay).shape == (SIZE[1], SIZE[0], 3)

    from perspectivenet_ros import detection_msgs

    if detection_msgs.UNAVAILABLE is None:  # the node's structured outputs are recorded too, one per frame
        from perspectivenet_ros.runners import DETECTIONS_2D_TOPIC, DETECTIONS_TOPIC, LABEL_INFO_TOPIC

        assert len(found[DETECTIONS_TOPIC]) == len(found[DETECTIONS_2D_TOPIC]) == FRAMES
        assert len(found[LABEL_INFO_TOPIC]) == 1
        for msg in found[DETECTIONS_TOPIC]:
            boxes = detection_msgs.boxes_from_detections(msg)[0]
            np.testing.assert_allclose(boxes, boxes_from_markers(markers_by_stamp[stamp_of(msg)])[0], atol=1e-9)

    # mcap + mcap-ros2-support read the same bag
    mcap_file = next(out.glob("*.mcap"))
    with mcap_file.open("rb") as stream:
        decoded = list(read_ros2_messages(stream, topics=[MARKERS_TOPIC]))
    assert len(decoded) == FRAMES and decoded[0].ros_msg.markers[1].ns == "boxes"

    # direct mode gives the same boxes without DDS
    direct = tmp_path / "direct_out"
    run_replay(bag, direct, predictor, "--through", "direct", "--fast", "--no-overlay")
    direct_markers = outputs(direct)[MARKERS_TOPIC]
    assert OVERLAY_TOPIC not in outputs(direct)
    for msg in direct_markers:
        np.testing.assert_allclose(boxes_from_markers(msg)[0], boxes_from_markers(markers_by_stamp[stamp_of(msg)])[0],
                                   atol=1e-6)


def test_forced_rate_does_not_wait_for_the_node(bag, tmp_path, predictor):
    out = tmp_path / "forced"
    summary = run_replay(bag, out, predictor, "--rate", "100", "--no-overlay")  # 5 frames in ~8 ms
    assert summary["frames_sent"] == FRAMES and summary["frames_answered"] == 0  # nothing awaited
    answered = summary["frames_with_markers"]
    assert 1 <= answered <= FRAMES
    # The rest were replaced unread: in the node's slot (counted) or in DDS's depth-1 history.
    assert answered + summary["frames_dropped_by_node"] <= FRAMES
    assert len(outputs(out)[MARKERS_TOPIC]) == answered


def sqlite3_copy(bag: Path, out: Path) -> Path:
    """The same messages in a rosbag2 sqlite3 bag (rosbags' Writer)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from perspectivenet_core.data.bag import open_typestore

    with Writer(out, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connections = {}
        for topic, msgtype, time_ns, raw in iter_messages(bag, deserialize=False):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=open_typestore())
            writer.write(connections[topic], time_ns, raw)
    return out


def test_sqlite3_bag_and_bare_mcap_inputs(bag, tmp_path, predictor):
    bare = next(bag.glob("*.mcap"))
    summary = run_replay(bare, tmp_path / "from_mcap", predictor, "--through", "direct", "--fast", "--no-overlay")
    assert summary["frames_answered"] == FRAMES
    expected = {stamp_of(m): boxes_from_markers(m)[0] for m in outputs(tmp_path / "from_mcap")[MARKERS_TOPIC]}
    sqlite_bag = sqlite3_copy(bag, tmp_path / "sqlite_bag")
    assert list(sqlite_bag.glob("*.db3"))
    summary = run_replay(sqlite_bag, tmp_path / "from_sqlite", predictor, "--through", "direct", "--fast",
                         "--no-overlay")
    assert summary["frames_answered"] == FRAMES
    for msg in outputs(tmp_path / "from_sqlite")[MARKERS_TOPIC]:
        np.testing.assert_array_equal(boxes_from_markers(msg)[0], expected[stamp_of(msg)])


def test_eval_of_ground_truth_against_itself_is_perfect(bag, tmp_path):
    report, files = evaluate_bag(bag, TOPIC_MARKERS, tmp_path / "eval", plots=False)
    assert report["main"]["mAP_all"] == pytest.approx(1.0)
    assert files["json"].is_file() and files["md"].is_file()
    # A misspelt markers topic is an error naming the bag's topics, not the images read as markers
    with pytest.raises(BagError, match=r"no topic /ground_truth/marker in this bag; it has .*/ground_truth/markers"):
        evaluate_bag(bag, "/ground_truth/marker", tmp_path / "eval_typo", plots=False)


def test_missing_truncated_and_unreadable_inputs_name_the_file(tmp_path, bag, capsys):
    missing = tmp_path / "nothing_here"
    assert main([str(missing)]) == EXIT_ERROR
    assert str(missing) in capsys.readouterr().err
    not_a_bag = tmp_path / "empty_dir"
    not_a_bag.mkdir()
    assert main([str(not_a_bag)]) == EXIT_ERROR
    assert str(not_a_bag) in capsys.readouterr().err
    truncated = tmp_path / "truncated.mcap"
    data = next(bag.glob("*.mcap")).read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    code = main([str(truncated), "--through", "direct", "--out", str(tmp_path / "t_out")])
    err = capsys.readouterr().err
    assert code == EXIT_ERROR and str(truncated) in err and "truncated" in err


def _child_env() -> dict[str, str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    if "LD_LIBRARY_PATH" not in env:
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


@pytest.mark.slow
def test_replay_cli_with_eval(bag, tmp_path, tiny_checkpoint):
    out = tmp_path / "cli_out"
    result = subprocess.run([sys.executable, "-m", "perspectivenet_ros.replay", str(bag), "--out", str(out),
                             "--model", str(tiny_checkpoint), "--score-threshold", "0", "--max-detections", "20",
                             "--fast", "--eval", "--threads", "1"],
                            env=_child_env(), capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    assert "frame" in result.stderr  # the progress bar
    evaluation = out.with_name(out.name + "_eval")
    for name in ("report.json", "report.md", "pr_curves.png", "pp_error_hist.png"):
        assert (evaluation / name).is_file(), name
    assert '"ap3d@0.15"' in result.stdout


@pytest.mark.slow
def test_interrupted_replay_leaves_a_readable_bag(tmp_path, tiny_checkpoint):
    long_bag = synth_bag(tmp_path / "long", 30, seed=1, rate_hz=10.0)
    out = tmp_path / "interrupted"
    child = subprocess.Popen([sys.executable, "-m", "perspectivenet_ros.replay", str(long_bag), "--out", str(out),
                              "--model", str(tiny_checkpoint), "--score-threshold", "0", "--max-detections", "20",
                              "--threads", "1"],
                             env=_child_env(), stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    log: list[str] = []
    reader = threading.Thread(target=lambda: log.extend(iter(lambda: child.stderr.read(64), "")), daemon=True)
    reader.start()
    try:
        wait_for(lambda: re.search(r"\b([3-9]|[12]\d)/30\b", "".join(log)) or child.poll() is not None, 150,
                 "three frames replayed")
        child.send_signal(signal.SIGINT)
        child.wait(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    reader.join(timeout=5)
    assert child.returncode == EXIT_INTERRUPTED, "".join(log)
    assert (out / "metadata.yaml").is_file()
    found = outputs(out)
    stamps = {stamp_of(m) for m in found[TOPIC_IMAGE]}
    assert 3 <= len(found[MARKERS_TOPIC]) < 30
    assert {stamp_of(m) for m in found[MARKERS_TOPIC]} <= stamps
    with next(out.glob("*.mcap")).open("rb") as stream:
        assert len(list(read_ros2_messages(stream, topics=[MARKERS_TOPIC]))) == len(found[MARKERS_TOPIC])


@pytest.mark.slow
def test_a_detector_already_on_the_camera_topics_does_not_mix_into_the_recording(bag, tmp_path, predictor, graph):
    """A user's /perspectivenet node listening to the same topics: one marker array per frame all the same."""
    remaps = ["--ros-args", "-r", "image:=/camera/image_raw", "-r", "camera_info:=/camera/camera_info",
              "-r", "imu:=/imu/data"]
    from perspectivenet_ros.detector_node import DetectorNode

    other = graph.add(DetectorNode(predictor, context=graph.context, cli_args=remaps))  # named /perspectivenet
    out = tmp_path / "out"
    summary = run_replay(bag, out, predictor, "--fast")
    found = outputs(out)
    assert summary["frames_with_markers"] == FRAMES and len(found[MARKERS_TOPIC]) == FRAMES
    stamps = [stamp_of(m) for m in found[MARKERS_TOPIC]]
    assert len(set(stamps)) == FRAMES
    wait_for(lambda: other.core.stats.snapshot()["frames_received"] > 0, what="the user's node to see the frames")


@pytest.mark.slow
def test_another_publisher_on_the_input_topics_is_reported(bag, tmp_path, predictor, graph, capsys):
    """A live camera on the bag's image topic would mix its frames in: the replay lists it and warns."""
    from sensor_msgs.msg import Image

    from perspectivenet_ros.recorder import BagRecorder
    from perspectivenet_ros.replay import ReplayOptions, detector_params, inspect_bag
    from perspectivenet_ros.runners import NodeRunner

    graph.publisher(Image, TOPIC_IMAGE)  # the "live camera"
    topics = inspect_bag(bag)
    params = detector_params(ReplayOptions(score_threshold=0.0), topics)
    with BagRecorder(tmp_path / "out") as recorder, NodeRunner(predictor, params, topics, recorder) as runner:
        wait_for(lambda: runner.other_publishers().get(TOPIC_IMAGE) == 1, what="the other publisher to be seen")
        summary = runner.finish()
    assert summary["other_publishers_on_inputs"] == {TOPIC_IMAGE: 1}
    assert "other publishers on the input topics" in capsys.readouterr().err


def test_replay_options_are_the_clis_and_refuse_bad_values():
    """replay() takes ReplayOptions (an API with real parameters); the CLI is a thin layer building one."""
    args = build_parser().parse_args(["in.mcap", "--through", "direct", "--rate", "2", "--no-overlay",
                                      "--pitch-deg", "12", "--frame-timeout", "5"])
    options = ReplayOptions.from_args(args)
    assert options == ReplayOptions(through="direct", rate=2.0, overlay=False, pitch_deg=12.0, frame_timeout_s=5.0)
    assert ReplayOptions.from_args(build_parser().parse_args(["in.mcap"])) == ReplayOptions()  # same defaults
    with pytest.raises(ValueError, match="--rate must be > 0"):
        ReplayOptions(rate=0.0)
    with pytest.raises(ValueError, match="through"):
        ReplayOptions(through="dds")
    with pytest.raises(TypeError):
        ReplayOptions("node")  # keyword-only

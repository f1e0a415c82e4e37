"""Full-size raw frames between two processes at the default QoS: not lost (issue #12 item 3).

A camera-driver stand-in (``python -m perspectivenet_ros.testing``: sensor-data QoS, 640×480 rgb8,
921,600 bytes a frame) and the ``detector`` executable run as two processes; this process only
listens to the markers. The camera gets the shipped Fast DDS profile as docs/ros.md tells a driver's
process; the detector sets it itself. Without the profile most of these frames were lost (8 of 20
at 5 Hz, measured; the table in docs/ros.md), so at most one of the 20 may go unanswered here: with the
profile the benchmark measured 19 and 20 of 20, and one frame can also be superseded in the node's one-slot
mailbox while a loaded machine runs the previous one (seen once in a full suite beside other work).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
from visualization_msgs.msg import MarkerArray

from perspectivenet_ros.dds import PROFILE_VARIABLE, PROFILE_VARIABLE_V3, profile_path
from perspectivenet_ros.testing import stamp_of, wait_for

FRAMES, PERIOD_S = 20, 0.25
#: Frames that may go unanswered (without the profile 5 to 16 of 20 are lost).
MAX_LOST = 1
START_TIMEOUT_S = 90.0


def _env(**extra) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in (PROFILE_VARIABLE, PROFILE_VARIABLE_V3)}
    if "LD_LIBRARY_PATH" not in env:
        env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)  # let the child bootstrap its own library path
    return {**env, "OMP_NUM_THREADS": "1", **extra}


@pytest.mark.slow
def test_full_size_frames_between_two_processes_at_most_one_lost(graph, tiny_checkpoint):
    markers = graph.subscribe(MarkerArray, "/perspectivenet/markers")
    detector = subprocess.Popen(
        [sys.executable, "-c", "from perspectivenet_ros.detector_node import main; main()", "--ros-args",
         "-p", f"model_path:={tiny_checkpoint}", "-p", "gravity_source:=fixed", "-p", "score_threshold:=0.0"],
        env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)  # default QoS: best effort
    camera = subprocess.Popen(
        [sys.executable, "-m", "perspectivenet_ros.testing", "--frames", str(FRAMES), "--period", str(PERIOD_S)],
        env=_env(**{PROFILE_VARIABLE: str(profile_path())}), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    try:
        wait_for(lambda: markers.messages or detector.poll() is not None or camera.poll() is not None,
                 START_TIMEOUT_S, "the detector to answer a warm-up frame")
        assert detector.poll() is None and camera.poll() is None, "a process exited early"
        camera.stdin.write("go\n")
        camera.stdin.flush()
        camera.wait(timeout=FRAMES * PERIOD_S + 30)
        expected = {1000 * 1_000_000_000 + int(k * PERIOD_S * 1e9) for k in range(FRAMES)}

        def answered() -> set[int]:
            return {stamp_of(m) for m in list(markers.messages)} & expected

        try:
            wait_for(lambda: answered() == expected, 10.0, "markers for every frame")
        except AssertionError:
            pass
        assert len(answered()) >= FRAMES - MAX_LOST, f"{FRAMES - len(answered())} of {FRAMES} full-size frames lost"
    finally:
        for child in (camera, detector):
            if child.poll() is None:
                child.send_signal(signal.SIGINT)
        output = detector.communicate(timeout=30)[0]
        camera.communicate(timeout=30)
    assert "Fast DDS profile for large frames" in output, output  # the detector set the profile itself

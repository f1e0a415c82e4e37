"""Every kind of bad input, one after another, against one ``detector`` process: it survives them all.

The ``detector`` executable runs in a child process as a user runs it (``main.run``, inference in
the main thread, ``warn_throttle_s:=30``): once reading raw ``image`` with ``gravity_source:=imu``
(so that it reads the ``imu`` topic too), once reading ``image/compressed``. Each is sent every kind
of docs/ros.md's "Input checking" that applies to it — the refused kinds of its table and the
warnings on frames that are still used — and the faults no input can provoke (a non-finite
detection, a model that cannot run, an error inside the node: the child's Predictor injects them on
frames marked by their top-left pixel). Each kind twice in a row (the second time another variant
where there is one), then a good frame. Checked:

- each refused frame is counted in /diagnostics under its ``skipped_<kind>`` and under no other
  kind (the test waits for the count, never for a fixed time);
- each used frame, and the good frame after every kind, is answered with the Predictor's markers;
- the process stays alive, answers a good frame after the whole battery and exits 0 on SIGINT;
- its log holds exactly one line per kind (the second frame of a kind is within ``warn_throttle_s``),
  naming the first frame's problem, and no other warning, no traceback, no rclpy "Logger severity"
  refusal, and none of libjpeg's own lines.
"""
from __future__ import annotations

import array
import signal
import subprocess
import sys
import textwrap
from collections import Counter

import cv2
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CompressedImage, Image

from hostile_inputs import jpeg_claiming, png_claiming
from perspectivenet_core.data.bag_messages import stamp_ns
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.testing import Camera, camera_info, child_env, header, imu, wait_for
from test_ros_detector import H, K, W, assert_markers_match, scene

S = 1_000_000_000
PITCH_DEG = 5.729577951308232  # 0.1 rad
LEVEL = (0.0, -9.81, 0.0)  # an Imu at rest on a level camera: pitch = roll = 0
START_TIMEOUT_S = 90.0
#: Both processes: 20 detections a frame, lossless inputs, one line per kind, a count seen within 50 ms.
PARAMS = ("score_threshold:=0.0", "max_detections:=20", "input_reliability:=reliable", "warn_throttle_s:=30.0",
          "diagnostics_period_s:=0.05")
#: Top-left pixels on which the child's Predictor fails as no input message can make it fail.
FAULTS = {"non_finite": (1, 2, 3), "inference_error": (4, 5, 6), "internal_error": (7, 8, 9)}

CHILD = f"FAULTS = {FAULTS!r}\n" + textwrap.dedent("""
    import sys

    import numpy as np

    from perspectivenet_core.predictor import Predictor
    from perspectivenet_ros.detector_node import DetectorNode
    from perspectivenet_ros.main import run

    predictor = Predictor.from_checkpoint(sys.argv[1], score_threshold=0.0, max_detections=20)
    predict = predictor.predict
    by_pixel = {pixel: fault for fault, pixel in FAULTS.items()}

    def faulty(rgb, K, **kwargs):
        fault = by_pixel.get(tuple(int(c) for c in rgb[0, 0]))
        if fault == "inference_error":  # the node's detect() turns it into a skipped frame
            raise ValueError("injected: the model cannot run on this frame")
        if fault == "internal_error":
            raise IndexError("injected failure inside the node")
        detections = predict(rgb, K, **kwargs)
        if fault == "non_finite":  # the first detection gets a NaN point: dropped, the others published
            detections.points = detections.points.copy()
            detections.points[0, 3, 1] = np.nan
        return detections

    predictor.predict = faulty
    raise SystemExit(run(lambda: DetectorNode(predictor, inference_thread=False), sys.argv[2:]))
""")


def marked(rgb: np.ndarray, fault: str) -> np.ndarray:
    """``rgb`` with the top-left pixel on which the child's Predictor injects ``fault``."""
    out = rgb.copy()
    out[0, 0] = FAULTS[fault]
    return out


class DetectorProcess:
    """The ``detector`` executable in a child process, the test's camera for it and its /diagnostics.

    Args:
        graph: the test's RosGraph (its node publishes the inputs and listens).
        checkpoint: the model the child loads.
        *params: ``name:=value`` parameters beside :data:`PARAMS`.
        compressed: the child reads ``image/compressed``.
    """

    def __init__(self, graph, checkpoint, *params: str, compressed: bool = False) -> None:
        argv = [sys.executable, "-c", CHILD, str(checkpoint), "--ros-args"]
        for param in (*PARAMS, *params, f"compressed:={str(compressed).lower()}"):
            argv += ["-p", param]
        self.graph = graph
        self.camera = Camera(graph, compressed=compressed)
        self.diagnostics = graph.subscribe(DiagnosticArray, "/diagnostics")
        self.skips: Counter[str] = Counter()  # the frames sent to be refused, by kind
        self.answered = 0  # the frames sent to be used
        self.child = subprocess.Popen(argv, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True)

    def wait_ready(self, imu_input: bool = False) -> None:
        """Wait until the child subscribes to every input, publishes markers and reports on /diagnostics."""
        camera = self.camera

        def ready() -> bool:
            return (camera.image.get_subscription_count() > 0 and camera.info.get_subscription_count() > 0
                    and (not imu_input or camera.imu.get_subscription_count() > 0)
                    and self.graph.io.count_publishers(camera.markers_topic) > 0 and bool(self.diagnostics.messages))

        wait_for(lambda: ready() or self.child.poll() is not None, START_TIMEOUT_S, "the detector process's topics")
        self.assert_alive("at start-up")

    def assert_alive(self, when: str) -> None:
        assert self.child.poll() is None, f"the detector process exited {when} (status {self.child.returncode})"

    def values(self) -> dict[str, str]:
        """The KeyValues of the newest /diagnostics report ({} before the first one)."""
        messages = self.diagnostics.messages
        return {kv.key: kv.value for kv in messages[-1].status[0].values} if messages else {}

    def skipped(self) -> dict[str, int]:
        return {key[len("skipped_"):]: int(value) for key, value in self.values().items()
                if key.startswith("skipped_")}

    def skip(self, kind: str, image, info=None, imu_msg=None) -> None:
        """Send a frame the node must refuse as ``kind``; wait until /diagnostics counts it, and it alone."""
        self.skips[kind] += 1
        self.camera.send(image, info, imu_msg, wait=False)
        wait_for(lambda: self.skipped().get(kind, 0) >= self.skips[kind] or self.child.poll() is not None,
                 what=f"'{kind}' frame {self.skips[kind]} to be counted")
        self.assert_alive(f"after a '{kind}' frame")
        assert self.skipped() == dict(self.skips), f"counted {self.skipped()}, sent {dict(self.skips)}"

    def answer(self, image, info, imu_msg, expected) -> None:
        """Send a frame the node must use; its markers must be ``expected``'s (Detections)."""
        self.answered += 1
        markers = self.camera.send(image, info, imu_msg)
        assert_markers_match(markers, expected, image.header)
        self.assert_alive("after a used frame")

    def wait_settled(self) -> dict[str, str]:
        """The first /diagnostics report that counts every frame sent (processed or skipped)."""
        def settled():
            values = self.values()
            done = values.get("frames_processed") == str(self.answered) and self.skipped() == dict(self.skips)
            return values if done else None

        return wait_for(settled, what=f"{self.answered} processed frames and the skips {dict(self.skips)}")

    def finish(self) -> str:
        """SIGINT the child (if it still runs) and return its combined stdout and stderr."""
        if self.child.poll() is None:
            self.child.send_signal(signal.SIGINT)
        try:
            return self.child.communicate(timeout=30)[0]
        except subprocess.TimeoutExpired:
            self.child.kill()
            self.child.communicate()
            raise


def assert_one_line_per_kind(output: str, lines_of: dict[str, tuple[str, str]]) -> None:
    """Exactly one log line per kind, holding both of its texts; no other warning or error, no traceback.

    Args:
        output: the child's combined stdout and stderr.
        lines_of: kind → (a text in every line of that kind, a text only its first frame's line has).
    """
    assert "Traceback" not in output and "Logger severity" not in output, output
    lines = output.splitlines()
    for kind, (every, first) in lines_of.items():
        found = [line for line in lines if every in line]
        assert len(found) == 1 and first in found[0], (kind, found, output)
    reported = [line for line in lines if "[WARN]" in line or "[ERROR]" in line]
    assert len(reported) == len(lines_of), output


def skip_line(kind: str, first: str) -> tuple[str, str]:
    return f"'{kind}' skips so far", first


@pytest.mark.slow
def test_every_bad_input_kind_one_after_another_in_one_detector_process(graph, tiny_checkpoint, predictor):
    rgb = scene()
    assert tuple(rgb[0, 0]) not in FAULTS.values()
    expected = predictor.predict(rgb, K, 0.0, 0.0)
    detector = DetectorProcess(graph, tiny_checkpoint, "gravity_source:=imu", "camera_info_timeout_s:=0.0")

    def stamped(step_ns: int = S // 10):
        return header(graph.next_stamp(step_ns))

    def image(hdr, picture: np.ndarray = rgb, **fields) -> Image:
        msg = rgb_to_image(picture, hdr)
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg

    def info(hdr, camera: np.ndarray = K, width: int = W, height: int = H):
        return camera_info(camera, width, height, hdr)

    def good() -> None:
        hdr = stamped()
        detector.answer(image(hdr), info(hdr), imu(LEVEL, hdr), expected)

    K_zero = K.copy()
    K_zero[0, 0] = 0.0
    # kind → two functions of a header giving (image, CameraInfo or None, Imu or None); bad_camera_info: refused
    # when it arrives (fx = 0), then when the frame is rectified (3 distortion coefficients: OpenCV takes 4, 5, 8 ...)
    refused = {
        "bad_encoding": [lambda h: (image(h, encoding="yuv422"), info(h), imu(LEVEL, h)),
                         lambda h: (image(h, encoding="32FC1"), info(h), imu(LEVEL, h))],
        "bad_image": [lambda h: (image(h, data=array.array("B", bytes(3 * W * H - 7))), info(h), imu(LEVEL, h)),
                      lambda h: (image(h, step=3 * W - 1), info(h), imu(LEVEL, h))],
        "bad_size": [lambda h: (Image(header=h, width=200_000, height=2, encoding="mono8", step=200_000), info(h),
                                imu(LEVEL, h)),
                     lambda h: (Image(header=h, width=0, height=0, encoding="rgb8"), info(h), imu(LEVEL, h))],
        "bad_camera_info": [lambda h: (image(h), info(h, K_zero), imu(LEVEL, h)),
                            lambda h: (image(h), camera_info(K, W, H, h, D=[0.1, 0.0, 0.0]), imu(LEVEL, h))],
        "camera_info_mismatch": [lambda h: (image(h), info(h, width=W + 2), imu(LEVEL, h)),
                                 lambda h: (image(h), info(h, height=H + 2), imu(LEVEL, h))],
        "stale_camera_info": [lambda h: (image(h), None, imu(LEVEL, h)),  # 5 s after the last CameraInfo
                              lambda h: (image(h), None, imu(LEVEL, h))],
        "stale_imu": [lambda h: (image(h), info(h), None),  # 5 s after the last Imu
                      lambda h: (image(h), info(h), imu(LEVEL, header(stamp_ns(h) + 3 * S)))],  # 3 s ahead
        "bad_imu": [lambda h: (image(h), info(h), imu((0.0, 0.0, 0.0), h)),
                    lambda h: (image(h), info(h), imu((float("nan"), -9.81, 0.0), h))],
        "inference_error": [lambda h: (image(h, marked(rgb, "inference_error")), info(h), imu(LEVEL, h))] * 2,
        "internal_error": [lambda h: (image(h, marked(rgb, "internal_error")), info(h), imu(LEVEL, h))] * 2,
    }
    jumps = {"stale_camera_info": 5 * S, "stale_imu": 5 * S}  # stamped 5 s after the frame before (else 0.1 s)
    non_finite = marked(rgb, "non_finite")
    used = {  # kind → (image, CameraInfo, Imu) of a header, the Detections its markers hold
        "frame_id_mismatch": (lambda h: (image(h), camera_info(K, W, H, header(stamp_ns(h), "other_frame")),
                                         imu(LEVEL, h)), expected),
        "non_finite": (lambda h: (image(h, non_finite), info(h), imu(LEVEL, h)),
                       predictor.predict(non_finite, K, 0.0, 0.0).select(np.arange(1, 20))),
    }
    try:
        detector.wait_ready(imu_input=True)
        for _ in range(2):  # before any CameraInfo (camera_info_timeout_s 0: warned at once)
            detector.skip("no_camera_info", image(stamped()))
        for _ in range(2):  # with a CameraInfo, before any Imu
            hdr = stamped()
            detector.skip("no_imu", image(hdr), info(hdr))
        good()
        for kind, variants in refused.items():
            for variant in variants:
                detector.skip(kind, *variant(stamped(jumps.get(kind, S // 10))))
            good()
        for kind, (messages, detections) in used.items():
            for _ in range(2):
                detector.answer(*messages(stamped()), detections)
            good()
        good()
        values = detector.wait_settled()
        detector.assert_alive("after the battery")
    finally:
        output = detector.finish()
    assert detector.child.returncode == 0, output
    kinds = ["no_camera_info", "no_imu", *refused]
    assert dict(detector.skips) == dict.fromkeys(kinds, 2)
    assert values["frames_dropped"] == "0" and values["detections_non_finite"] == "2", values
    assert values["frames_received"] == str(detector.answered + 2 * len(kinds)), values
    assert_one_line_per_kind(output, {
        "no_camera_info": skip_line("no_camera_info", "no CameraInfo received on 'camera_info' for"),
        "no_imu": skip_line("no_imu", "no Imu message has been received"),
        "bad_encoding": skip_line("bad_encoding", "'yuv422'"),
        "bad_image": skip_line("bad_image", f"{3 * W * H - 7} data bytes"),
        "bad_size": skip_line("bad_size", "200000x2"),
        "bad_camera_info": skip_line("bad_camera_info", "[[0.0, 0.0, 63.5]"),
        "camera_info_mismatch": skip_line("camera_info_mismatch", f"CameraInfo is for {W + 2}x{H}"),
        "stale_camera_info": skip_line("stale_camera_info", "CameraInfo nearest in stamp is 5.000 s away"),
        "stale_imu": skip_line("stale_imu", "the latest Imu is 5.000 s away"),
        "bad_imu": skip_line("bad_imu", "[0.0, 0.0, 0.0] gives no gravity direction"),
        "inference_error": skip_line("inference_error", "injected: the model cannot run"),
        "internal_error": ("frame failed: IndexError: injected failure inside the node", "[ERROR]"),
        "frame_id_mismatch": ("CameraInfo frame_id 'other_frame' differs", "[WARN]"),
        "non_finite": ("with a non-finite box or point dropped", "1 detection(s)"),
    })


@pytest.mark.slow
def test_every_compressed_input_kind_one_after_another_in_one_detector_process(graph, tiny_checkpoint, predictor):
    rgb = scene()
    jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    seen = cv2.cvtColor(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    expected = predictor.predict(seen, K, 0.1, 0.0)
    sos = jpeg.index(b"\xff\xda")
    small = cv2.resize(scene(), (16, 16))
    detector = DetectorProcess(graph, tiny_checkpoint, "gravity_source:=fixed", f"pitch_deg:={PITCH_DEG}",
                               compressed=True)

    def frame(data: bytes, width: int = W, height: int = H, fmt: str = "jpeg"):
        hdr = header(graph.next_stamp())
        return CompressedImage(header=hdr, format=fmt, data=data), camera_info(K, width, height, hdr), None

    refused = {  # kind → the two frames' (data, CameraInfo width, height, format)
        "bad_size": [(jpeg_claiming(12000, 12000), W, H, "jpeg"), (png_claiming(12000, 12000), W, H, "png")],
        "bad_compressed": [(b"", W, H, "png"), (jpeg[:len(jpeg) // 2], W, H, "jpeg")],  # no data; cut short
        "damaged_compressed": [(jpeg_claiming(640, 480, small), 640, 480, "jpeg"),  # 16×16 of data under 640×480
                               (jpeg[:len(jpeg) * 3 // 5] + b"\xff\xd9", W, H, "jpeg")],  # cut short, then EOI
    }
    try:
        detector.wait_ready()
        detector.answer(*frame(jpeg), expected)
        for kind, variants in refused.items():
            for variant in variants:
                detector.skip(kind, *frame(*variant))
            detector.answer(*frame(jpeg), expected)
        for junk in (b"\x00\x00", b"\x00\x00\x00"):  # harmless: the picture is whole, the frame is used
            detector.answer(*frame(jpeg[:sos] + junk + jpeg[sos:]), expected)
        detector.answer(*frame(jpeg), expected)
        values = detector.wait_settled()
        detector.assert_alive("after the battery")
    finally:
        output = detector.finish()
    assert detector.child.returncode == 0, output
    assert dict(detector.skips) == dict.fromkeys(refused, 2)
    assert values["frames_dropped"] == "0" and values["frames_damaged"] == "4", values
    assert values["frames_received"] == str(detector.answered + 2 * len(refused)), values
    assert_one_line_per_kind(output, {
        "bad_size": skip_line("bad_size", "its jpeg header declares 12000x12000"),
        "bad_compressed": skip_line("bad_compressed", "has no data"),
        "damaged_compressed": skip_line("damaged_compressed", "Corrupt JPEG data: premature end of data segment"),
        "decoder_warning": ("decoder warning on a frame that is used", "2 extraneous bytes before marker 0xda"),
    })
    libjpeg = [line for line in output.splitlines() if "Corrupt JPEG data" in line or "Premature end" in line]
    assert len(libjpeg) == 2 and all("[WARN]" in line for line in libjpeg), libjpeg  # the node's lines only

"""Hostile and broken inputs against the live node (issue 23): a decompression bomb, absurd intrinsics,
a camera OpenCV cannot rectify, a future-stamped CameraInfo, damaged JPEGs — each refused or answered
as documented, with one throttled line per problem and nothing else on stderr.
"""
from __future__ import annotations

import math
import time

import cv2
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CompressedImage

from hostile_inputs import jpeg_claiming, png_claiming
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.testing import Camera, camera_info, header, wait_for
from test_ros_detector import H, K, W, assert_markers_match, scene
from test_ros_inputs import send_bad, skipped

PITCH = 5.729577951308232  # 0.1 rad
MB = 1024 * 1024


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise AssertionError(f"no {field} in /proc/self/status")


def markers_finite(msg) -> bool:
    for m in msg.markers:
        p, q, s = m.pose.position, m.pose.orientation, m.scale
        values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, s.x, s.y, s.z]
        values += [c for pt in m.points for c in (pt.x, pt.y, pt.z)]
        if not all(math.isfinite(v) for v in values):
            return False
    return True


def test_decompression_bomb_refused_fast_and_without_the_memory(graph, predictor):
    """A JPEG / PNG claiming 12000×12000 (> max_image_side 8192; OpenCV took 432 MB and seconds for it)."""
    node = graph.detector(predictor, compressed=True, gravity_source="fixed", pitch_deg=PITCH)
    camera = Camera(graph, compressed=True)
    camera.wait_connected()
    rgb = scene()
    jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    seen = cv2.cvtColor(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)

    def good() -> None:
        hdr = header(graph.next_stamp())
        markers = camera.send(CompressedImage(header=hdr, format="jpeg", data=jpeg), camera_info(K, W, H, hdr))
        assert_markers_match(markers, predictor.predict(seen, K, 0.1, 0.0), hdr)

    good()
    for fmt, bomb in (("jpeg", jpeg_claiming(12000, 12000)), ("png", png_claiming(12000, 12000))):
        with open("/proc/self/clear_refs", "w") as refs:
            refs.write("5")  # VmHWM := VmRSS now: the peak from here on
        rss_before, start = _status_kb("VmRSS"), time.perf_counter()
        send_bad(camera, node, "bad_size", CompressedImage(header=header(graph.next_stamp()), format=fmt, data=bomb))
        elapsed, peak_growth_mb = time.perf_counter() - start, (_status_kb("VmHWM") - rss_before) / 1024
        assert elapsed < 0.5, f"{fmt} bomb took {elapsed:.2f} s to refuse"
        assert peak_growth_mb < 60, f"{fmt} bomb raised the peak RSS by {peak_growth_mb:.0f} MB"
        good()


def test_absurd_intrinsics_are_refused_and_nothing_non_finite_is_published(graph, predictor, capfd):
    node = graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH)
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    for entries in ({(0, 0): 1e300, (1, 1): 1e300}, {(0, 2): 1e300}, {(0, 0): 1e50, (1, 1): 1e50}):
        bad = K.copy()
        for entry, value in entries.items():
            bad[entry] = value
        hdr = header(graph.next_stamp())
        send_bad(camera, node, "bad_camera_info", rgb_to_image(rgb, hdr), camera_info(bad, W, H, hdr))
        markers, hdr = camera.send_rgb(rgb, K)
        assert_markers_match(markers, predictor.predict(rgb, K, 0.1, 0.0), hdr)
    assert all(markers_finite(m) for m in camera.markers.messages)
    assert len(camera.markers.messages) == 3  # only the good frames were answered
    assert "outside 1.28..128000 px" in capfd.readouterr().err


def test_a_camera_opencv_cannot_rectify_is_one_throttled_warning(graph, predictor, capfd):
    """P with a zero last row and distortion (a driver bug) made cv2.initUndistortRectifyMap raise every frame."""
    node = graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH, warn_throttle_s=60.0)
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    P = np.concatenate([K, np.zeros((3, 1))], 1)
    P[2] = 0.0
    for _ in range(5):
        hdr = header(graph.next_stamp())
        send_bad(camera, node, "bad_camera_info", rgb_to_image(rgb, hdr),
                 camera_info(K, W, H, hdr, D=[0.1, 0.0, 0.0, 0.0, 0.0], P=P))
    assert skipped(node, "bad_camera_info") == 5 and skipped(node, "internal_error") == 0
    markers, hdr = camera.send_rgb(rgb, K)
    assert_markers_match(markers, predictor.predict(rgb, K, 0.1, 0.0), hdr)
    lines = [line for line in capfd.readouterr().err.splitlines() if "frame" in line and "CameraInfo" in line]
    assert len(lines) == 1 and "CameraInfo P cannot be the rectified camera matrix" in lines[0], lines


def test_a_future_stamped_camera_info_does_not_break_pairing(graph, predictor):
    """After CameraInfos stamped +1e6 s and nanosec = 4e9, an image still waits for its own CameraInfo."""
    node = graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH)
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    markers, _ = camera.send_rgb(rgb, K)
    future = header(graph.next_stamp() + 1_000_000 * 1_000_000_000)
    jumped = header(graph.next_stamp())
    jumped.stamp.nanosec = 4_000_000_000  # +4 s, unnormalised
    for hdr in (future, jumped):
        infos = node.core.camera_infos_received
        camera.info.publish(camera_info(K, W, H, hdr))
        wait_for(lambda: node.core.camera_infos_received > infos, what="the future-stamped CameraInfo")
    K_own = K.copy()
    K_own[0, 0] = K_own[1, 1] = 130.0
    for _ in range(2):
        hdr = header(graph.next_stamp())
        camera.send(rgb_to_image(rgb, hdr), wait=False)
        time.sleep(0.1)  # the image's own CameraInfo arrives 100 ms after it
        markers = camera.send(rgb_to_image(rgb, hdr), camera_info(K_own, W, H, hdr))
        assert_markers_match(markers, predictor.predict(rgb, K_own, 0.1, 0.0), hdr)
    assert skipped(node, "stale_camera_info") == 0


def test_unnormalised_nanosec_is_carried_into_sec_in_the_outputs(graph, predictor):
    graph.detector(predictor, gravity_source="fixed", pitch_deg=PITCH)
    camera = Camera(graph)
    camera.wait_connected()
    rgb = scene()
    hdr = header(graph.next_stamp())
    hdr.stamp.nanosec += 1_500_000_000
    markers = camera.send(rgb_to_image(rgb, hdr), camera_info(K, W, H, hdr))
    stamp = markers.markers[0].header.stamp
    assert (stamp.sec, stamp.nanosec) == (hdr.stamp.sec + 1, hdr.stamp.nanosec - 1_000_000_000)


def test_damaged_jpegs_are_counted_and_libjpeg_stays_off_stderr(graph, predictor, capfd):
    node = graph.detector(predictor, compressed=True, gravity_source="fixed", pitch_deg=PITCH,
                          warn_throttle_s=60.0, diagnostics_period_s=0.1)
    camera = Camera(graph, compressed=True)
    camera.wait_connected()
    diagnostics = graph.subscribe(DiagnosticArray, "/diagnostics")
    short = jpeg_claiming(640, 480, cv2.resize(scene(), (16, 16)))  # 16×16 of data under a 640×480 header
    for _ in range(6):
        hdr = header(graph.next_stamp())
        send_bad(camera, node, "damaged_compressed", CompressedImage(header=hdr, format="jpeg", data=short),
                 camera_info(K, 640, 480, hdr))
    rgb = scene()
    jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    sos = jpeg.index(b"\xff\xda")
    junk = jpeg[:sos] + b"\x00\x00" + jpeg[sos:]  # harmless: the picture is whole, the frame is used
    seen = cv2.cvtColor(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    hdr = header(graph.next_stamp())
    markers = camera.send(CompressedImage(header=hdr, format="jpeg", data=junk), camera_info(K, W, H, hdr))
    assert_markers_match(markers, predictor.predict(seen, K, 0.1, 0.0), hdr)

    def report():
        for msg in list(diagnostics.messages):
            values = {kv.key: kv.value for kv in msg.status[0].values}
            if values.get("frames_damaged") == "7" and values.get("frames_processed") == "1":
                return values
        return None

    values = wait_for(report, what="a /diagnostics report with 7 damaged frames")
    assert values["skipped_damaged_compressed"] == "6"
    err = capfd.readouterr().err.splitlines()
    libjpeg = [line for line in err if "Corrupt JPEG data" in line]
    assert len(libjpeg) == 2, libjpeg  # one throttled line per kind, from the node's logger
    assert any("frame skipped" in line and "premature end" in line for line in libjpeg)
    assert any("decoder warning on a frame that is used" in line for line in libjpeg)

"""Hostile inputs at the core: a compressed frame's declared size, the codec's stderr, CameraInfo ranges."""
from __future__ import annotations

import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from hostile_inputs import RGB, jpeg_claiming, png_claiming
from perspectivenet_core.data import compressed
from perspectivenet_core.data.bag_messages import (BadInputError, camera_from_info, camera_info_msg,
                                                   compressed_image_msg, header, image_from_msg)

HDR = header(1_000_000_123, "cam")


def message(data: bytes, fmt: str = "jpeg"):
    msg = compressed_image_msg(RGB, HDR)
    msg.format, msg.data = fmt, np.frombuffer(data, np.uint8)
    return msg


def test_declared_size_is_read_from_the_header():
    u8 = lambda b: np.frombuffer(b, np.uint8)  # noqa: E731
    assert compressed.declared_size(u8(jpeg_claiming(30000, 30000))) == ("jpeg", 30000, 30000)
    assert compressed.declared_size(u8(cv2.imencode(".jpg", RGB)[1].tobytes())) == ("jpeg", 128, 96)
    assert compressed.declared_size(u8(png_claiming(20000, 7))) == ("png", 20000, 7)
    progressive = cv2.imencode(".jpg", RGB, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])[1]
    assert compressed.declared_size(progressive.reshape(-1)) == ("jpeg", 128, 96)
    for junk in (b"GIF89a....", b"\xff\xd8\xff\xda\x00\x02", b"\x89PNG\r\n\x1a\n\x00\x00"):
        with pytest.raises(ValueError):
            compressed.declared_size(u8(junk))


@pytest.mark.parametrize("data, fmt", [(jpeg_claiming(30000, 30000), "jpeg"), (png_claiming(30000, 30000), "png")])
def test_a_decompression_bomb_is_refused_before_decoding(data, fmt):
    msg = message(data, fmt)
    with pytest.raises(BadInputError, match=f"its {fmt} header declares 30000x30000, outside 1..8192") as error:
        image_from_msg(msg)
    assert error.value.kind == "bad_size"


def test_opencv_cap_applies_where_the_core_is_imported_first():
    """OPENCV_IO_MAX_IMAGE_PIXELS (8192²) set by perspectivenet_core before cv2 loads: a 9000² JPEG is refused."""
    code = ("import perspectivenet_core, cv2, numpy as np, sys\n"
            "data = np.frombuffer(sys.stdin.buffer.read(), np.uint8)\n"
            "try:\n    print(cv2.imdecode(data, cv2.IMREAD_COLOR))\n"
            "except cv2.error as e:\n    print('refused', 'CV_IO_MAX_IMAGE_PIXELS' in str(e))\n")
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_IO_MAX_IMAGE_PIXELS"}
    out = subprocess.run([sys.executable, "-c", code], input=jpeg_claiming(9000, 9000), capture_output=True,
                         env=env, timeout=60)
    assert out.stdout.decode().strip() == "refused True", out.stderr.decode()[-2000:]


def test_damaged_jpeg_is_refused_and_libjpeg_says_nothing_on_stderr(capfd):
    short = jpeg_claiming(640, 480, cv2.resize(RGB, (16, 16)))  # 16×16 of data under a 640×480 header
    with pytest.raises(BadInputError, match="premature end of data segment") as error:
        image_from_msg(message(short))
    assert error.value.kind == "damaged_compressed" and "\n" not in str(error.value)
    good = cv2.imencode(".jpg", RGB)[1].tobytes()
    sos = good.index(b"\xff\xda")
    junk = good[:sos] + b"\x00\x00" + good[sos:]  # junk between segments: the picture is whole
    notes: list[str] = []
    np.testing.assert_array_equal(image_from_msg(message(junk), notes=notes), image_from_msg(message(good)))
    assert notes == ["Corrupt JPEG data: 2 extraneous bytes before marker 0xda"]
    os.write(2, b"another thread's line\n")
    err = capfd.readouterr().err
    assert "Corrupt JPEG" not in err and "another thread's line" in err


def test_other_stderr_lines_written_while_decoding_are_passed_on(capfd):
    result, ours = compressed._TRAP.run(lambda: os.write(2, b"Corrupt JPEG data: x\nsomeone else\n"))
    assert ours == ["Corrupt JPEG data: x"]
    assert capfd.readouterr().err == "someone else\n"


K = np.array([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("entry, value, why", [
    ((0, 0), 1e300, "focal lengths"), ((1, 1), 1e50, "focal lengths"), ((0, 0), 1e-300, "focal lengths"),
    ((0, 2), 1e300, "principal point"), ((1, 2), -1e4, "principal point"), ((0, 1), 1e4, "skew"),
    ((2, 2), 0.0, "last row"),
])
def test_intrinsics_outside_the_physical_range_are_refused(entry, value, why):
    bad = K.copy()
    bad[entry] = value
    with pytest.raises(BadInputError, match=why) as error:
        camera_from_info(camera_info_msg(bad, 640, 480, HDR))
    assert error.value.kind == "bad_camera_info"


def test_p_of_a_distorted_camera_is_checked():
    info = camera_info_msg(K, 640, 480, HDR, D=np.array([0.1, 0, 0, 0, 0]))
    info.p = np.array([[500.0, 0, 319.5, 0], [0, 500, 239.5, 0], [0, 0, 0, 0]]).reshape(-1)  # driver bug
    with pytest.raises(BadInputError, match="CameraInfo P cannot be the rectified camera matrix .*last row"):
        camera_from_info(info)
    info.p = np.zeros(12)  # unset: K is used
    assert camera_from_info(info).distorted
    undistorted = camera_info_msg(K, 640, 480, HDR)
    undistorted.p = np.zeros(12) + 7.0  # unused without distortion: not a reason to refuse
    assert camera_from_info(undistorted).frame_id == "cam"


def test_binning_and_roi_are_applied_to_an_undistorted_camera():
    info = camera_info_msg(K, 640, 480, HDR)
    info.binning_x = info.binning_y = 2
    info.roi.x_offset, info.roi.y_offset, info.roi.width, info.roi.height = 100, 40, 400, 300
    camera = camera_from_info(info)
    assert (camera.width, camera.height) == (200, 150)
    np.testing.assert_allclose(camera.K, [[250.0, 0, (319.5 - 100) / 2], [0, 250.0, (239.5 - 40) / 2], [0, 0, 1]])
    info.d = np.array([0.1, 0, 0, 0, 0])
    with pytest.raises(BadInputError, match="binning 2x2 / roi 400x300\\+100\\+40 and distortion"):
        camera_from_info(info)
    info.d = np.zeros(5)
    info.roi.width = 600  # 100 + 600 > 640
    with pytest.raises(BadInputError, match="does not fit the 640x480 sensor"):
        camera_from_info(info)

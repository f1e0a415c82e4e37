"""Message → numpy converters and rectification, without a ROS graph (rclpy message classes only)."""
from __future__ import annotations

import array

import cv2
import numpy as np
import pytest
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from perspectivenet_core.geometry import gravity_from_pitch_roll
from perspectivenet_core.data.bag_messages import BadInputError, CameraModel, camera_from_info, image_from_msg
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.params import DetectorParams
from perspectivenet_ros.pipeline import gravity
from perspectivenet_ros.rectify import Rectifier, new_camera_matrix
from perspectivenet_ros.testing import camera_info, header, imu

RNG = np.random.default_rng(7)
RGB = RNG.integers(0, 256, (5, 6, 3), dtype=np.uint8)
PAD = 3  # bytes of row padding in every raw test image


def raw_image(pixels: np.ndarray, encoding: str, bigendian: bool = False, pad: int = PAD) -> Image:
    """An Image whose rows carry ``pad`` junk bytes after the pixels."""
    h, w = pixels.shape[:2]
    row = pixels.reshape(h, -1).view(np.uint8).reshape(h, -1)
    junk = np.full((h, pad), 0xAB, dtype=np.uint8)
    data = np.concatenate([row, junk], axis=1)
    return Image(height=h, width=w, encoding=encoding, is_bigendian=int(bigendian), step=data.shape[1],
                 data=array.array("B", data.tobytes()))


@pytest.mark.parametrize("encoding, pixels, expected", [
    ("rgb8", RGB, RGB),
    ("bgr8", np.ascontiguousarray(RGB[..., ::-1]), RGB),
    ("rgba8", np.dstack([RGB, np.full(RGB.shape[:2], 9, np.uint8)]), RGB),
    ("bgra8", np.dstack([RGB[..., ::-1], np.full(RGB.shape[:2], 9, np.uint8)]), RGB),
    ("mono8", RGB[..., 0], np.repeat(RGB[..., :1], 3, axis=2)),
])
def test_raw_encodings_with_row_padding(encoding, pixels, expected):
    np.testing.assert_array_equal(image_from_msg(raw_image(np.ascontiguousarray(pixels), encoding)), expected)


@pytest.mark.parametrize("bigendian", [False, True])
def test_mono16_honours_endianness_and_maps_full_range(bigendian):
    values = np.array([[0, 257, 65535], [128, 1000, 30000]], dtype=np.uint16)
    pixels = values.astype(">u2" if bigendian else "<u2")
    rgb = image_from_msg(raw_image(pixels, "mono16", bigendian))
    expected = np.rint(values / 257.0).astype(np.uint8)
    np.testing.assert_array_equal(rgb, np.repeat(expected[..., None], 3, axis=2))
    assert rgb[0, 2, 0] == 255 and rgb[0, 1, 0] == 1


def test_bad_raw_images_name_the_problem():
    good = raw_image(RGB, "rgb8")
    short = raw_image(RGB, "rgb8")
    short.data = short.data[:-1]
    with pytest.raises(BadInputError, match="expected step\\*height") as error:
        image_from_msg(short)
    assert error.value.kind == "bad_image"
    long = raw_image(RGB, "rgb8")
    long.data = long.data + array.array("B", [0])
    with pytest.raises(BadInputError, match="bytes"):
        image_from_msg(long)
    unknown = raw_image(RGB, "rgb8")
    unknown.encoding = "yuv422"
    with pytest.raises(BadInputError, match="yuv422") as error:
        image_from_msg(unknown)
    assert error.value.kind == "bad_encoding"
    narrow = raw_image(RGB, "rgb8", pad=0)
    narrow.step, narrow.width = 6, 6  # 6 bytes cannot hold a row of 6 rgb8 pixels
    narrow.data = narrow.data[: 6 * 5]
    with pytest.raises(BadInputError, match="step"):
        image_from_msg(narrow)
    huge = Image(height=5, width=100_000, encoding="rgb8", step=300_000)
    with pytest.raises(BadInputError, match="100000x5") as error:
        image_from_msg(huge)
    assert error.value.kind == "bad_size"
    zero = Image(height=0, width=0, encoding="rgb8", step=0)
    with pytest.raises(BadInputError, match="0x0"):
        image_from_msg(zero)
    np.testing.assert_array_equal(image_from_msg(good), RGB)


def test_jpeg_and_png_compressed_images():
    big = RNG.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    ok, png = cv2.imencode(".png", cv2.cvtColor(big, cv2.COLOR_RGB2BGR))
    assert ok
    np.testing.assert_array_equal(image_from_msg(CompressedImage(format="png", data=png.tobytes())), big)
    smooth = np.zeros((24, 32, 3), np.uint8)
    smooth[..., 0] = np.linspace(0, 250, 32, dtype=np.uint8)  # red grows to the right
    smooth[..., 2] = 200  # constant blue: a swapped channel order would show at once
    ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(smooth, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 95])
    decoded = image_from_msg(CompressedImage(format="rgb8; jpeg compressed bgr8", data=jpeg.tobytes()))
    assert decoded.shape == smooth.shape and decoded.dtype == np.uint8
    assert np.abs(decoded.astype(int) - smooth.astype(int)).max() < 12  # lossy, but the same picture
    ok, png16 = cv2.imencode(".png", np.full((4, 5), 65535, np.uint16))
    assert (image_from_msg(CompressedImage(format="16UC1; png compressed", data=png16.tobytes())) == 255).all()


def test_bad_compressed_images():
    with pytest.raises(BadInputError, match="no data") as error:
        image_from_msg(CompressedImage(format="jpeg", data=b""))
    assert error.value.kind == "bad_compressed"
    with pytest.raises(BadInputError, match="could not be decoded"):
        image_from_msg(CompressedImage(format="jpeg", data=b"\xff\xd8\xff not really a jpeg"))
    ok, png = cv2.imencode(".png", np.zeros((4, 70, 3), np.uint8))
    with pytest.raises(BadInputError, match="70x4") as error:
        image_from_msg(CompressedImage(format="png", data=png.tobytes()), max_side=64)
    assert error.value.kind == "bad_size"


def test_rgb_to_image_round_trip_keeps_header():
    hdr = header(1_234_000_000_007, "cam")
    msg = rgb_to_image(RGB, hdr)
    assert (msg.encoding, msg.width, msg.height, msg.step) == ("rgb8", 6, 5, 18)
    assert msg.header.stamp.nanosec == 7 and msg.header.frame_id == "cam"
    np.testing.assert_array_equal(image_from_msg(msg), RGB)


K = np.array([[100.0, 0.0, 32.0], [0.0, 110.0, 24.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("fx, fy", [(0.0, 110.0), (-100.0, 110.0), (float("nan"), 110.0), (100.0, float("inf"))])
def test_unusable_focal_lengths_are_refused(fx, fy):
    bad = K.copy()
    bad[0, 0], bad[1, 1] = fx, fy
    with pytest.raises(BadInputError, match="CameraInfo K") as error:
        camera_from_info(camera_info(bad, 64, 48, header(0)))
    assert error.value.kind == "bad_camera_info"


def test_camera_model_keeps_distortion_and_P():
    P = np.concatenate([K * [[0.9], [0.9], [1.0]], np.zeros((3, 1))], 1)
    camera = camera_from_info(camera_info(K, 64, 48, header(0), D=[0.1, 0, 0, 0, 0], P=P))
    assert camera.distorted and (camera.width, camera.height) == (64, 48)
    np.testing.assert_array_equal(new_camera_matrix(camera), P[:, :3])
    no_p = camera_from_info(camera_info(K, 64, 48, header(0), P=np.zeros((3, 4))))
    assert not no_p.distorted
    np.testing.assert_array_equal(new_camera_matrix(no_p), K)
    with pytest.raises(BadInputError, match="size"):
        camera_from_info(CameraInfo(width=0, height=48, k=list(K.reshape(-1))))


@pytest.mark.parametrize("model, D", [("plumb_bob", [-0.3, 0.1, 0.001, -0.002, 0.0]),
                                      ("rational_polynomial", [-0.3, 0.1, 0.001, -0.002, 0.0, 0.05, 0.0, 0.0])])
def test_rectification_moves_a_dot_where_opencv_undistorts_it(model, D):
    width, height = 64, 48
    camera = camera_from_info(camera_info(K, width, height, header(0), D=D, model=model))
    rectifier = Rectifier()
    target = np.array([52.0, 40.0])  # where the dot must land in the rectified image
    # Distort the target: the pixel of the raw image that rectification maps onto it.
    norm = cv2.undistortPoints(target.reshape(1, 1, 2), K, np.zeros(5)).reshape(2)
    raw, _ = cv2.projectPoints(np.array([[norm[0], norm[1], 1.0]]), np.zeros(3), np.zeros(3), K, np.array(D))
    u, v = np.rint(raw.reshape(2)).astype(int)
    image = np.zeros((height, width, 3), np.uint8)
    image[v - 1:v + 2, u - 1:u + 2] = 255
    rectified, K_new = rectifier.rectify(image, camera)
    np.testing.assert_array_equal(K_new, K)  # P = [K 0]
    expected = cv2.undistortPoints(np.array([[[u, v]]], np.float64), K, np.array(D), P=K).reshape(2)
    ys, xs = np.nonzero(rectified[..., 0] > 128)
    assert abs(xs.mean() - expected[0]) < 1.0 and abs(ys.mean() - expected[1]) < 1.0
    assert abs(expected[0] - target[0]) < 1.5 and abs(expected[1] - target[1]) < 1.5
    first = rectifier.maps(camera)
    rectifier.rectify(image, camera)
    assert len(rectifier) == 1 and rectifier.maps(camera)[0] is first[0]  # cached per CameraInfo


def test_unknown_distortion_model_is_refused():
    camera = camera_from_info(camera_info(K, 64, 48, header(0), D=[0.1, 0, 0, 0, 0], model="weird"))
    with pytest.raises(BadInputError, match="weird"):
        Rectifier().rectify(np.zeros((48, 64, 3), np.uint8), camera)


@pytest.mark.parametrize("D", [[0.1, 0.01, 0.0], [0.1] * 6])
def test_a_distortion_opencv_cannot_take_is_a_clear_camera_info_problem(D):
    """3 plumb_bob coefficients: one BadInputError (a throttled warning in the node), not an OpenCV assertion."""
    camera = camera_from_info(camera_info(K, 64, 48, header(0), D=D))
    with pytest.raises(BadInputError, match=f"needs 4, 5, 8, 12, 14 coefficients; got {len(D)}") as error:
        Rectifier().rectify(np.zeros((48, 64, 3), np.uint8), camera)
    assert error.value.kind == "bad_camera_info"


def test_gravity_from_imu_in_the_optical_frame():
    def gravity_from_imu(msg):  # the node's path: pitch and roll of an Imu in the camera optical frame
        return gravity(DetectorParams(gravity_source="imu"), msg)

    level = gravity_from_imu(imu([0.0, -9.81, 0.0], header(0)))
    np.testing.assert_allclose(level, (0.0, 0.0), atol=1e-12)
    g = gravity_from_pitch_roll(np.array(0.2), np.array(-0.1))
    np.testing.assert_allclose(gravity_from_imu(imu(-9.81 * g, header(0))), (0.2, -0.1), atol=1e-9)
    for accel in ([0.0, 0.0, 0.0], [float("nan"), -9.8, 0.0]):
        with pytest.raises(BadInputError, match="linear_acceleration") as error:
            gravity_from_imu(imu(accel, header(0)))
        assert error.value.kind == "bad_imu"


def test_a_camera_opencv_refuses_is_one_line_bad_camera_info_and_remembered():
    """P's last row zero (bypassing camera_from_info's check): OpenCV raises; the refusal is cached."""
    P = np.concatenate([K, np.zeros((3, 1))], 1)
    P[2] = 0.0
    camera = CameraModel(64, 48, K, np.array([0.1, 0, 0, 0, 0]), P, "plumb_bob")
    rectifier = Rectifier()
    messages = []
    for _ in range(2):
        with pytest.raises(BadInputError, match="OpenCV cannot build rectification maps") as error:
            rectifier.rectify(np.zeros((48, 64, 3), np.uint8), camera)
        assert error.value.kind == "bad_camera_info" and "\n" not in str(error.value)
        messages.append(str(error.value))
    assert len(rectifier) == 1 and messages[0] == messages[1]
    assert isinstance(rectifier._maps[camera.key], BadInputError)  # not rebuilt for the next frame

"""numpy ↔ ROS 2 messages for bags, without rclpy: rosbags' Jazzy message classes.

Builders (numpy → rosbags message): :func:`header`, :func:`image_msg`,
:func:`compressed_image_msg`, :func:`camera_info_msg`, :func:`imu_msg`,
:func:`marker_array_msg`. Decoders (message → numpy) only read attributes, so they
accept rosbags messages *and* rclpy messages alike: :func:`image_from_msg`,
:func:`image_array_from_msg`, :func:`camera_from_info`, :func:`gravity_from_imu`. They are the
one home of decoding and its checks — for bags and for the live node — and raise
:class:`BadInputError` (a ValueError, :mod:`.input_errors`) whose ``kind`` names the problem; CameraInfo
checks live in :mod:`.camera_info`, the compressed-frame header and codec in :mod:`.compressed`.

Convention:
    - Image data rows are ``step`` bytes (≥ width · bytes per pixel; padding ignored);
      multi-byte pixels follow ``is_bigendian``.
    - The Imu is expressed in the camera optical frame C; at rest its
      ``linear_acceleration`` is ``−9.81 · g_C`` (docs/design.md), and
      ``orientation_covariance[0] = −1`` marks "no orientation" (REP 145).
"""
from __future__ import annotations

from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from . import compressed
from .camera_info import CameraModel, camera_from_info  # noqa: F401 (re-exported)
from .input_errors import BadInputError
from .markers import MarkerSpec

#: Standard gravity (m/s²) used for the synthetic accelerometer reading.
STANDARD_GRAVITY = 9.81
#: JPEG quality of CompressedImage frames.
JPEG_QUALITY = 95
#: Largest accepted image width or height (pixels) unless the caller passes another limit.
MAX_IMAGE_SIDE = 8192
#: encoding → (channels, numpy dtype, channel order to reach RGB or None for mono).
ENCODINGS: dict[str, tuple[int, str, tuple[int, ...] | None]] = {
    "rgb8": (3, "u1", (0, 1, 2)), "bgr8": (3, "u1", (2, 1, 0)),
    "rgba8": (4, "u1", (0, 1, 2)), "bgra8": (4, "u1", (2, 1, 0)),
    "mono8": (1, "u1", None), "8UC1": (1, "u1", None),
    "mono16": (1, "u2", None), "16UC1": (1, "u2", None),
    "8UC3": (3, "u1", (2, 1, 0)),  # OpenCV's default channel order is BGR
}


@lru_cache(maxsize=1)
def open_typestore():
    """The rosbags typestore of ROS 2 Jazzy (message classes, CDR (de)serialisation)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _t(name: str):
    return open_typestore().types[name]


def header(stamp_ns: int, frame_id: str):
    """std_msgs/Header with ``stamp = stamp_ns`` split into (sec, nanosec)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return _t("std_msgs/msg/Header")(stamp=_t("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec),
                                     frame_id=frame_id)


def stamp_ns(hdr: Any) -> int:
    """Nanoseconds of a Header's stamp."""
    return int(hdr.stamp.sec) * 1_000_000_000 + int(hdr.stamp.nanosec)


def image_msg(rgb: np.ndarray, hdr: Any, encoding: str = "rgb8"):
    """sensor_msgs/Image from an RGB uint8 (H, W, 3) array (``rgb8`` or ``bgr8``)."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"image must be uint8 (H, W, 3); got {rgb.dtype} {rgb.shape}")
    if encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"image_msg writes 'rgb8' or 'bgr8'; got {encoding!r}")
    pix = rgb if encoding == "rgb8" else rgb[..., ::-1]
    h, w = rgb.shape[:2]
    return _t("sensor_msgs/msg/Image")(header=hdr, height=h, width=w, encoding=encoding, is_bigendian=0,
                                       step=3 * w, data=np.ascontiguousarray(pix).reshape(-1))


def compressed_image_msg(rgb: np.ndarray, hdr: Any, quality: int = JPEG_QUALITY):
    """sensor_msgs/CompressedImage, ``format = "jpeg"``, from an RGB uint8 array."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError(f"OpenCV could not JPEG-encode an image of shape {rgb.shape}")
    return _t("sensor_msgs/msg/CompressedImage")(header=hdr, format="jpeg", data=buf.reshape(-1))


def camera_info_msg(K: np.ndarray, width: int, height: int, hdr: Any, D: np.ndarray | None = None):
    """sensor_msgs/CameraInfo: K, D (plumb_bob, zeros by default), R = I, P = [K | 0]."""
    K = np.asarray(K, dtype=np.float64).reshape(3, 3)
    D = np.zeros(5) if D is None else np.asarray(D, dtype=np.float64).reshape(-1)
    P = np.concatenate([K, np.zeros((3, 1))], 1)
    roi = _t("sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return _t("sensor_msgs/msg/CameraInfo")(
        header=hdr, height=int(height), width=int(width), distortion_model="plumb_bob", d=D,
        k=K.reshape(-1), r=np.eye(3).reshape(-1), p=P.reshape(-1), binning_x=0, binning_y=0, roi=roi,
    )


def imu_msg(gravity_c: np.ndarray, hdr: Any):
    """sensor_msgs/Imu at rest: ``linear_acceleration = −9.81·g``, no orientation, zero rates."""
    a = -STANDARD_GRAVITY * np.asarray(gravity_c, dtype=np.float64) / np.linalg.norm(gravity_c)
    V = _t("geometry_msgs/msg/Vector3")
    no_orientation = np.zeros(9)
    no_orientation[0] = -1.0
    return _t("sensor_msgs/msg/Imu")(
        header=hdr, orientation=_t("geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=no_orientation, angular_velocity=V(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=V(x=float(a[0]), y=float(a[1]), z=float(a[2])),
        linear_acceleration_covariance=np.zeros(9),
    )


def marker_array_msg(specs: list[MarkerSpec], hdr: Any):
    """visualization_msgs/MarkerArray from :class:`MarkerSpec` (every marker gets ``hdr``)."""
    P, C = _t("geometry_msgs/msg/Point"), _t("std_msgs/msg/ColorRGBA")
    markers = []
    for s in specs:
        pose = _t("geometry_msgs/msg/Pose")(
            position=P(x=s.position[0], y=s.position[1], z=s.position[2]),
            orientation=_t("geometry_msgs/msg/Quaternion")(
                x=s.orientation[0], y=s.orientation[1], z=s.orientation[2], w=s.orientation[3]),
        )
        markers.append(_t("visualization_msgs/msg/Marker")(
            header=hdr, ns=s.ns, id=int(s.id), type=int(s.type), action=int(s.action), pose=pose,
            scale=_t("geometry_msgs/msg/Vector3")(x=s.scale[0], y=s.scale[1], z=s.scale[2]),
            color=C(r=s.color[0], g=s.color[1], b=s.color[2], a=s.color[3]),
            lifetime=_t("builtin_interfaces/msg/Duration")(sec=0, nanosec=0), frame_locked=False,
            points=[P(x=p[0], y=p[1], z=p[2]) for p in s.points], colors=[], texture_resource="",
            texture=_t("sensor_msgs/msg/CompressedImage")(header=hdr, format="", data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text=s.text, mesh_resource="",
            mesh_file=_t("visualization_msgs/msg/MeshFile")(filename="", data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False,
        ))
    return _t("visualization_msgs/msg/MarkerArray")(markers=markers)


def _bytes(data: Any) -> np.ndarray:
    if isinstance(data, np.ndarray):
        return data.reshape(-1).view(np.uint8) if data.dtype.itemsize == 1 else data.astype(np.uint8).reshape(-1)
    try:
        return np.frombuffer(memoryview(data).cast("B"), dtype=np.uint8)
    except TypeError:  # a plain sequence of ints
        return np.asarray(data, dtype=np.uint8).reshape(-1)


def _check_size(width: int, height: int, max_side: int) -> None:
    if not (0 < width <= max_side and 0 < height <= max_side):
        raise BadInputError(f"image size {width}x{height} is outside 1..{max_side} pixels per side", "bad_size")


def image_array_from_msg(msg: Any, *, max_side: int = MAX_IMAGE_SIDE) -> np.ndarray:
    """The pixels of a sensor_msgs/Image in their own layout and dtype.

    Returns:
        (H, W, C) or (H, W) array (uint8, or native-endian uint16 for 16-bit encodings).

    Raises:
        BadInputError: an encoding not in :data:`ENCODINGS` (``bad_encoding``), a side outside
        1..``max_side`` (``bad_size``), ``step`` shorter than a row or ``len(data) != step · height``
        (``bad_image``).
    """
    if msg.encoding not in ENCODINGS:
        raise BadInputError(f"unsupported image encoding {msg.encoding!r}; supported: {', '.join(ENCODINGS)}",
                            "bad_encoding")
    channels, kind, _ = ENCODINGS[msg.encoding]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    _check_size(w, h, max_side)
    itemsize = np.dtype(kind).itemsize
    row = w * channels * itemsize
    data = _bytes(msg.data)
    if step < row or data.size != step * h:
        raise BadInputError(f"image {w}x{h} {msg.encoding}: step {step} (need ≥ {row}) and {data.size} data bytes "
                            f"(expected step*height = {step}*{h} = {step * h}) do not fit", "bad_image")
    rows = data.reshape(h, step)[:, :row]
    dtype = np.dtype(kind).newbyteorder(">" if msg.is_bigendian else "<")
    pix = np.ascontiguousarray(rows).view(dtype).astype(np.dtype(kind).newbyteorder("="))
    return pix.reshape(h, w, channels) if channels > 1 else pix.reshape(h, w)


def _compressed_to_bgr(msg: Any, max_side: int, notes: list[str] | None) -> np.ndarray:
    data = _bytes(msg.data)
    what = f"compressed image ({msg.format!r}, {data.size} bytes)"
    if data.size == 0:
        raise BadInputError(f"compressed image ({msg.format!r}) has no data", "bad_compressed")
    try:
        fmt, width, height = compressed.declared_size(data)
    except ValueError as error:
        raise BadInputError(f"{what} could not be decoded: {error}", "bad_compressed") from None
    if not (0 < width <= max_side and 0 < height <= max_side):  # refused before anything is allocated
        raise BadInputError(f"{what}: its {fmt} header declares {width}x{height}, outside 1..{max_side} pixels "
                            "per side (max_image_side); not decoded", "bad_size")
    bgr, warnings, error = compressed.decode(data)
    if bgr is None:
        why = f": {error}" if error else (f": {'; '.join(warnings)}" if warnings else "")
        raise BadInputError(f"{what} could not be decoded{why}", "bad_compressed")
    damage = compressed.damaging(warnings)
    if damage:
        raise BadInputError(f"{what} is damaged (the decoder said: {'; '.join(damage)}); frame not used",
                            "damaged_compressed")
    if sorted(bgr.shape[:2]) != sorted((height, width)):  # (EXIF orientation may swap the sides)
        raise BadInputError(f"{what} decoded to {bgr.shape[1]}x{bgr.shape[0]} but its header declares "
                            f"{width}x{height}", "bad_compressed")
    if notes is not None:
        notes.extend(warnings)
    return bgr


def image_from_msg(msg: Any, *, max_side: int = MAX_IMAGE_SIDE, notes: list[str] | None = None) -> np.ndarray:
    """RGB uint8 (H, W, 3) from a sensor_msgs/Image or CompressedImage, checked (the one decoder).

    Mono images are replicated to 3 channels; 16-bit ones scaled to 8 bits (÷ 257);
    alpha is dropped; ``step`` padding and ``is_bigendian`` are honoured. CompressedImage:
    JPEG or PNG (recognised by their bytes, whatever ``format`` says); the size its header
    declares is checked *before* decoding (:func:`.compressed.declared_size`), and the codec's
    warnings never reach stderr: harmless ones (junk bytes between segments) are appended to
    ``notes`` and the frame is used, any other (data missing or corrupt) refuses it.

    Raises:
        BadInputError: as :func:`image_array_from_msg`; a CompressedImage with no data, not JPEG or
        PNG, or one OpenCV cannot decode (``bad_compressed``), whose header declares a side outside
        1..``max_side`` (``bad_size``), or that decodes with parts missing or corrupt
        (``damaged_compressed``).
    """
    if hasattr(msg, "format") and not hasattr(msg, "encoding"):
        return cv2.cvtColor(_compressed_to_bgr(msg, max_side, notes), cv2.COLOR_BGR2RGB)
    pix = image_array_from_msg(msg, max_side=max_side)
    _, _, order = ENCODINGS[msg.encoding]
    if order is None:
        if pix.dtype != np.uint8:
            pix = np.round(pix / 257.0).astype(np.uint8)
        return np.repeat(pix[..., None], 3, axis=2)
    # Slices, not fancy indexing (several times faster on a 640×480 stream); same values.
    if order == (0, 1, 2):
        return pix if pix.shape[-1] == 3 else np.ascontiguousarray(pix[..., :3])  # pix is a fresh copy
    if order == (2, 1, 0):
        return np.ascontiguousarray(pix[..., 2::-1])
    return np.ascontiguousarray(pix[..., list(order)])


def gravity_from_imu(msg: Any) -> np.ndarray:
    """Unit gravity (pointing down) in the Imu's frame: ``−a / |a|`` (accelerometer at rest).

    Raises:
        BadInputError (kind ``bad_imu``) if the acceleration is not finite or near zero (free fall, no data).
    """
    la = msg.linear_acceleration
    a = np.array([la.x, la.y, la.z], dtype=np.float64)
    n = float(np.linalg.norm(a))
    if not np.isfinite(a).all() or n < 1e-3:
        raise BadInputError(f"Imu linear_acceleration {a.tolist()} gives no gravity direction", "bad_imu")
    return -a / n

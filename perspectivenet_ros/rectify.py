"""Undistortion of images from a distorted camera, with maps cached per CameraInfo.

Convention:
    The rectified image keeps the input's size and its optical frame (the stereo
    rectification rotation ``R`` is not applied, so the detections stay in the header's
    ``frame_id``). Its intrinsics — the new camera matrix — are ``P[:, :3]`` when ``P`` holds
    a valid focal length, else ``K``: the matrix the inference then uses. Supported models:
    ``plumb_bob`` and ``rational_polynomial`` (cv2.initUndistortRectifyMap) and
    ``equidistant`` (cv2.fisheye).

A camera that cannot be rectified (its CameraInfo was checked by
:func:`~perspectivenet_core.data.bag_messages.camera_from_info`, yet OpenCV refuses it) raises
``BadInputError`` of kind ``bad_camera_info``, one line, and the refusal is cached like a map:
the next frame of that camera gets the same error without OpenCV being asked again.
"""
from __future__ import annotations

from collections import OrderedDict

import cv2
import numpy as np

from perspectivenet_core.data.bag_messages import BadInputError, CameraModel

PINHOLE_MODELS = ("plumb_bob", "rational_polynomial")
FISHEYE_MODELS = ("equidistant",)
#: Coefficient counts OpenCV's pinhole models take (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [τx τy]]]]).
PINHOLE_COEFFICIENTS = (4, 5, 8, 12, 14)
#: Distinct CameraInfos whose maps are kept (a stream has one; this bounds memory if it changes).
CACHE_SIZE = 4


def new_camera_matrix(camera: CameraModel) -> np.ndarray:
    """The rectified image's intrinsics: ``P[:, :3]`` if usable, else ``K`` (3, 3)."""
    P = camera.P[:, :3]
    if np.all(np.isfinite(P)) and P[0, 0] > 0 and P[1, 1] > 0:
        return P.copy()
    return camera.K.copy()


class Rectifier:
    """Undistorts images; the remap tables are computed once per distinct CameraInfo."""

    def __init__(self, cache_size: int = CACHE_SIZE) -> None:
        #: camera key → maps, or the BadInputError of a camera that cannot be rectified.
        self._maps: OrderedDict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray] | BadInputError] = OrderedDict()
        self._cache_size = cache_size

    def __len__(self) -> int:
        return len(self._maps)

    def maps(self, camera: CameraModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(map1, map2, K_new)`` for ``camera``, from the cache when possible."""
        key = camera.key
        if key not in self._maps:
            try:
                self._maps[key] = self._build(camera)
            except BadInputError as error:
                self._maps[key] = error
            while len(self._maps) > self._cache_size:
                self._maps.popitem(last=False)
        self._maps.move_to_end(key)
        found = self._maps[key]
        if isinstance(found, BadInputError):  # a stored refusal
            raise found.fresh()
        return found

    @staticmethod
    def _build(camera: CameraModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        try:
            return Rectifier._opencv_maps(camera)
        except cv2.error as error:  # a model OpenCV refuses: one line, the CameraInfo's problem
            raise BadInputError(f"OpenCV cannot build rectification maps for this CameraInfo "
                                f"({camera.distortion_model}, K {camera.K.tolist()}, D {camera.D.tolist()}, "
                                f"P {camera.P.tolist()}): {' '.join(str(error).split())}", "bad_camera_info") from None

    @staticmethod
    def _opencv_maps(camera: CameraModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        K_new = new_camera_matrix(camera)
        size = (camera.width, camera.height)
        model = camera.distortion_model.lower()
        if model in PINHOLE_MODELS:
            if camera.D.size not in PINHOLE_COEFFICIENTS:  # OpenCV would fail with an assertion per frame
                raise BadInputError(f"{camera.distortion_model} distortion needs "
                                    f"{', '.join(map(str, PINHOLE_COEFFICIENTS))} coefficients; got "
                                    f"{camera.D.size} ({camera.D.tolist()})", "bad_camera_info")
            map1, map2 = cv2.initUndistortRectifyMap(camera.K, camera.D, None, K_new, size, cv2.CV_16SC2)
        elif model in FISHEYE_MODELS:
            if camera.D.size < 4:
                raise BadInputError(f"equidistant distortion needs 4 coefficients; got {camera.D.size}",
                                    "bad_camera_info")
            map1, map2 = cv2.fisheye.initUndistortRectifyMap(
                camera.K, camera.D[:4], np.eye(3), K_new, size, cv2.CV_16SC2)
        else:
            raise BadInputError(f"cannot rectify distortion model {camera.distortion_model!r} "
                                f"(supported: {', '.join(PINHOLE_MODELS + FISHEYE_MODELS)})", "bad_camera_info")
        return map1, map2, K_new

    def rectify(self, rgb: np.ndarray, camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
        """``(rectified image (H, W, 3), K_new (3, 3))``; an undistorted camera passes through."""
        if not camera.distorted:
            return rgb, camera.K
        map1, map2, K_new = self.maps(camera)
        return cv2.remap(rgb, map1, map2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT), K_new

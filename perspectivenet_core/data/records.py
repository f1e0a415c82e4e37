"""In-memory records of annotated images: the one shape every reader and writer shares.

Units and frames follow docs/design.md: pixels with integer coordinates at pixel
centres; a *tight* 2D box of visible pixels spans ``[min − ½, max + ½]`` in both
axes; ``box3d`` is ``(cx, cy, cz, dx, dy, dz, yaw)`` in the level frame L; angles in
radians; ``points`` are the 9 perspective points ``[centre, a … h]`` in pixels.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


#: Omni3D's value of a field that is not available.
OMNI3D_UNAVAILABLE = -1


def _unavailable_box() -> np.ndarray:
    return np.full(4, float(OMNI3D_UNAVAILABLE))


@dataclass
class Omni3DAnnotation:
    """An annotation's fields as an Omni3D file gives them (Omni3D's DATA.md; −1 = unavailable).

    Kept verbatim (no defaults substituted) for the Omni3D evaluation protocol, which
    filters and scores on them; absent fields read as unavailable.
    """

    category_name: str  # the data set's own category name ("night stand", "books", ...)
    valid3d: bool = True  # Omni3D's valid3D
    behind_camera: bool = False
    visibility: float = OMNI3D_UNAVAILABLE  # in [0, 1] or −1
    truncation: float = OMNI3D_UNAVAILABLE  # in [0, 1] or −1
    bbox2d_tight: np.ndarray = field(default_factory=_unavailable_box)  # (4,) x1, y1, x2, y2 px, or −1s
    bbox2d_proj: np.ndarray = field(default_factory=_unavailable_box)  # (4,) projected 3D box, or −1s
    bbox2d_trunc: np.ndarray = field(default_factory=_unavailable_box)  # (4,) bbox2d_proj clipped to the image
    depth_error: float = OMNI3D_UNAVAILABLE  # metres, or −1
    lidar_pts: int = OMNI3D_UNAVAILABLE  # LiDAR points in the box, or −1
    segmentation_pts: int = OMNI3D_UNAVAILABLE  # instance-mask points, or −1
    center_cam: np.ndarray | None = None  # (3,) metres in the camera frame C (None: unusable)
    dimensions: np.ndarray | None = None  # (3,) [w, h, l] = [dz, dy, dx] metres (None: unusable)
    R_cam: np.ndarray | None = None  # (3, 3) object rotation in C (None: unusable)


@dataclass
class ObjectRecord:
    """One annotated object."""

    category: str  # one of perspectivenet_core.categories.CLASSES (a data set's own name if read that way)
    box2d: np.ndarray  # (4,) float64, tight visible box (x1, y1, x2, y2), pixels
    box3d: np.ndarray  # (7,) float64, amodal gravity-aligned box in L
    points: np.ndarray  # (9, 2) float64, perspective points, pixels
    visibility: float = 1.0  # visible pixels / unoccluded pixels, in [0, 1]
    truncation: float = 0.0  # share of the projected box outside the image, in [0, 1]
    ignore: bool = False  # kept in the data, skipped by training and evaluation
    object_id: int = -1  # annotation id, unique within a data set (-1: unassigned)
    omni3d: Omni3DAnnotation | None = None  # the Omni3D fields as read from a file (None: not read from one)


@dataclass
class ImageRecord:
    """One image with its camera and objects."""

    image_id: int
    width: int
    height: int
    K: np.ndarray  # (3, 3) float64 intrinsics
    pitch: float  # radians, > 0 looking down
    roll: float  # radians
    objects: list[ObjectRecord] = field(default_factory=list)
    file_name: str | None = None  # image path, relative to the data set's root
    image: np.ndarray | None = None  # (H, W, 3) uint8 RGB, when held in memory
    depth: np.ndarray | None = None  # (H, W) float32 metres along z, when available
    instance_mask: np.ndarray | None = None  # (H, W) int32: -1 background, i → objects[i]
    stamp_ns: int | None = None  # acquisition time (bags), nanoseconds

    def load_image(self, root: str | Path | None = None) -> np.ndarray:
        """The RGB image: the array held in memory, or ``root / file_name`` read with OpenCV."""
        if self.image is not None:
            return self.image
        if self.file_name is None:
            raise ValueError(f"image {self.image_id} has neither pixels nor a file name")
        import cv2

        path = Path(root or ".") / self.file_name
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"{path}: cannot read image (missing or not an image)")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

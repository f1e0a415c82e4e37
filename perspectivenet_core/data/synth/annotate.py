"""Ground truth of a rendered scene: instance mask, tight 2D boxes, perspective points,
visibility and truncation per object.

Convention: a tight 2D box of visible pixels spans ``[min − ½, max + ½]`` (pixel
centres at integers); visibility = visible pixels / pixels the object covers in the
image when rendered alone (its *unoccluded* pixels); truncation = share of the area
of the convex hull of its projected Box3D corners that lies outside the image
``[−½, W − ½] × [−½, H − ½]``. Objects with no unoccluded pixel in the image (fully
outside the view) are dropped; objects below ``min_visibility`` or with fewer than
``min_visible_pixels`` visible pixels are kept with ``ignore=True`` (fully occluded
ones get the box of their projected corners clipped to the image).
"""
from __future__ import annotations

import cv2
import numpy as np

from ...geometry import box_corners, clip_boxes2d, perspective_points
from ..records import ObjectRecord
from .camera import Camera
from .config import SynthConfig
from .placement import Placed
from .render import PartTable, Raycast

#: A hull whose area is under this share of its bounding square's is a point or a segment (OpenCV's
#: float32 hull of collinear points can be a sliver of a few thousandths of a px²).
DEGENERATE_HULL_SHARE = 1e-6


def truncation(corners_uv: np.ndarray, width: int, height: int) -> float:
    """Share of the convex hull of ``corners_uv`` (8, 2) outside the image ``[−½, W − ½] × [−½, H − ½]``, in [0, 1].

    OpenCV's polygon functions take float32: coordinates are taken relative to the image
    centre first, to keep them small (the share agrees with shapely's float64 to 1e-6, see the
    tests). A degenerate hull (a point or a segment, see :data:`DEGENERATE_HULL_SHARE`) counts as
    fully truncated.
    """
    centre = np.array([(width - 1) / 2, (height - 1) / 2])
    uv = (np.asarray(corners_uv, dtype=np.float64) - centre).astype(np.float32)
    hull = cv2.convexHull(uv)
    area = cv2.contourArea(hull)
    if not area > DEGENERATE_HULL_SHARE * float(np.ptp(uv, axis=0).max()) ** 2:
        return 1.0
    w, h = width / 2, height / 2
    image = np.array([[-w, -h], [w, -h], [w, h], [-w, h]], dtype=np.float32)
    inside, _ = cv2.intersectConvexConvex(hull, image)
    return float(np.clip(1.0 - inside / area, 0.0, 1.0))


def tight_boxes(mask: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Tight boxes (n, 4) of the pixels of each instance id 0..n−1 and their pixel counts (n,)."""
    H, W = mask.shape
    flat = mask.ravel()
    idx = np.flatnonzero(flat >= 0)
    ids = flat[idx]
    counts = np.bincount(ids, minlength=n)[:n]
    boxes = np.zeros((n, 4), dtype=np.float64)
    if len(idx):
        order = np.argsort(ids, kind="stable")
        ids, idx = ids[order], idx[order]
        u, v = idx % W, idx // W
        starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
        present = ids[starts]
        boxes[present, 0] = np.minimum.reduceat(u, starts) - 0.5
        boxes[present, 1] = np.minimum.reduceat(v, starts) - 0.5
        boxes[present, 2] = np.maximum.reduceat(u, starts) + 0.5
        boxes[present, 3] = np.maximum.reduceat(v, starts) + 0.5
    return boxes, counts


def kept_objects(objects: list[Placed], ray: Raycast) -> list[int]:
    """Indices of the objects that get a record: annotated ones with an unoccluded pixel in the image."""
    return [i for i, o in enumerate(objects) if o.annotate and ray.unoccluded[i] > 0]


def annotate(camera: Camera, objects: list[Placed], table: PartTable, ray: Raycast,
             config: SynthConfig) -> tuple[list[ObjectRecord], np.ndarray]:
    """Object records and the instance mask (H, W) int32 (−1 background, i → records[i])."""
    keep = kept_objects(objects, ray)
    remap = np.full(len(objects) + 1, -1, dtype=np.int32)  # last slot: background (part −1)
    remap[keep] = np.arange(len(keep), dtype=np.int32)
    owner = np.append(table.owner, len(objects)).astype(np.int64)  # part −1 → background slot
    mask = remap[owner[ray.part]]
    if not keep:
        return [], mask
    boxes2d, visible = tight_boxes(mask, len(keep))
    boxes3d = np.stack([objects[i].box3d() for i in keep])
    points = perspective_points(boxes3d, camera.K, np.float64(camera.pitch), np.float64(camera.roll))
    corners_uv, _ = camera.project(box_corners(boxes3d))
    records = []
    for j, i in enumerate(keep):
        vis = float(visible[j] / ray.unoccluded[i])
        ignore = vis < config.min_visibility or visible[j] < config.min_visible_pixels
        b2d = boxes2d[j]
        if visible[j] == 0:
            proj = np.concatenate([corners_uv[j].min(0), corners_uv[j].max(0)]).astype(np.float64)
            b2d = clip_boxes2d(proj, float(camera.width), float(camera.height))
        records.append(ObjectRecord(
            category=objects[i].category, box2d=b2d.astype(np.float64), box3d=boxes3d[j].astype(np.float64),
            points=np.asarray(points[j], dtype=np.float64), visibility=min(vis, 1.0),
            truncation=truncation(corners_uv[j], camera.width, camera.height), ignore=bool(ignore),
        ))
    return records, mask

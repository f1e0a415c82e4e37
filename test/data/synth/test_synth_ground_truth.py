"""SynthRooms ground truth against the rendered pixels, for a few hundred random scenes.

Every check is computed independently of the generator's own bookkeeping: projections
with numpy, hulls and overlaps with shapely, 3D points from the depth map.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPoint, Polygon

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.geometry import box_corners, box_points, camera_to_level
from perspectivenet_core.data.synth import SynthConfig, build_scene
from perspectivenet_core.data.synth.annotate import truncation
from perspectivenet_core.data.synth.camera import sample_camera

SMALL = SynthConfig(size=(160, 120))
NUM_SMALL_SCENES = 200
#: Tolerances: pixels for the hull test, metres for the depth-in-box test.
HULL_TOL_PX = 1.0
#: Truncation (a share of the hull's area): OpenCV's float32 polygons against shapely's float64.
TRUNCATION_TOL = 1e-6
DEPTH_TOL_M = 2e-3


def _rot_y(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _project(points_l: np.ndarray, K: np.ndarray, pitch: float, roll: float) -> tuple[np.ndarray, np.ndarray]:
    """Independent numpy projection: p_C = R_z(roll) R_x(pitch) p_L, then K."""
    cp, sp, cr, sr = math.cos(pitch), math.sin(pitch), math.cos(roll), math.sin(roll)
    Rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    Rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    pc = points_l @ (Rz @ Rx).T
    uvw = pc @ K.T
    return uvw[:, :2] / uvw[:, 2:], pc[:, 2]


def _shapely_truncation(corners_uv: np.ndarray, width: int, height: int) -> float:
    """Independent reference: share of the corners' hull outside [−½, W − ½] × [−½, H − ½], with shapely."""
    hull = MultiPoint([tuple(p) for p in corners_uv]).convex_hull
    if hull.area <= 0:
        return 1.0
    return 1.0 - hull.intersection(shapely.box(-0.5, -0.5, width - 0.5, height - 0.5)).area / hull.area


def test_truncation_matches_shapely_on_thousands_of_hulls():
    rng = np.random.default_rng(7)
    W, H = 640, 480
    checked = {"inside": 0, "partly": 0, "outside": 0}
    for k in range(2000):
        centre = rng.uniform([-300, -200], [W + 300, H + 200])
        corners = centre + rng.normal(0.0, rng.uniform(1.0, 250.0), (8, 2))
        ref = _shapely_truncation(corners, W, H)
        assert truncation(corners, W, H) == pytest.approx(ref, abs=TRUNCATION_TOL), f"hull {k}"
        checked["inside" if ref == 0 else "outside" if ref == 1 else "partly"] += 1
    assert min(checked.values()) > 50, checked  # every case is exercised
    # Degenerate hulls (a point, a segment) count as fully truncated, as in shapely.
    assert truncation(np.full((8, 2), 10.0), W, H) == 1.0
    assert truncation(np.stack([np.linspace(0, 100, 8)] * 2, 1), W, H) == 1.0


def _footprint(box: np.ndarray) -> Polygon:
    corners = box_corners(box)[:4]  # top face a b c d, in cyclic order
    return Polygon([(float(x), float(z)) for x, _, z in corners])


def _boxes_overlap(a: np.ndarray, b: np.ndarray, tol: float = 1e-4) -> bool:
    va = (a[1] - a[4] / 2, a[1] + a[4] / 2)
    vb = (b[1] - b[4] / 2, b[1] + b[4] / 2)
    if min(va[1], vb[1]) - max(va[0], vb[0]) <= tol:
        return False
    return _footprint(a).intersection(_footprint(b)).area > tol * tol


def _part_boxes(placed) -> np.ndarray:
    """(P, 7) boxes of an object's parts in L."""
    parts = placed.model.parts
    centres = placed.centre + parts[:, :3] @ _rot_y(placed.yaw).T
    return np.concatenate([centres, parts[:, 3:], np.full((len(parts), 1), placed.yaw)], 1)


def check_scene(scene) -> int:
    """All per-object invariants of one scene; returns the number of objects checked."""
    rec = scene.record
    H, W = rec.height, rec.width
    assert rec.image.shape == (H, W, 3) and rec.image.dtype == np.uint8
    assert rec.depth.shape == (H, W) and rec.depth.dtype == np.float32
    assert rec.instance_mask.shape == (H, W) and rec.instance_mask.dtype == np.int32
    mask = rec.instance_mask
    assert mask.min() >= -1 and mask.max() < len(rec.objects)
    Kinv = np.linalg.inv(rec.K)
    for i, obj in enumerate(rec.objects):
        assert obj.category in CLASSES
        # Perspective points: projection of [centre, a..h] of the Box3D.
        uv, z = _project(box_points(obj.box3d), rec.K, rec.pitch, rec.roll)
        assert (z > 0).all()
        np.testing.assert_allclose(obj.points, uv, atol=1e-6)
        assert 0.0 <= obj.visibility <= 1.0 and 0.0 <= obj.truncation <= 1.0
        vs, us = np.nonzero(mask == i)
        if len(us) == 0:
            assert obj.ignore, f"object {i} ({obj.category}) has no visible pixel but is not ignored"
            continue
        # 2D box = tight box of the mask, [min − ½, max + ½].
        np.testing.assert_array_equal(obj.box2d, [us.min() - 0.5, vs.min() - 0.5, us.max() + 0.5, vs.max() + 0.5])
        # Visible pixels inside the hull of the projected corners.
        hull = MultiPoint([tuple(p) for p in uv[1:]]).convex_hull.buffer(HULL_TOL_PX)
        assert shapely.contains_xy(hull, us.astype(float), vs.astype(float)).all(), f"object {i} leaks its hull"
        assert obj.truncation == pytest.approx(_shapely_truncation(uv[1:], W, H), abs=TRUNCATION_TOL)
        # Depth → 3D point in L → inside the Box3D.
        d = rec.depth[vs, us].astype(np.float64)
        pc = (np.stack([us, vs, np.ones_like(us)], 1).astype(np.float64) @ Kinv.T) * d[:, None]
        pl = camera_to_level(pc, np.float64(rec.pitch), np.float64(rec.roll))
        local = (pl - obj.box3d[:3]) @ _rot_y(obj.box3d[6])
        excess = np.abs(local) - obj.box3d[3:6] / 2
        assert excess.max() < DEPTH_TOL_M, f"object {i} ({obj.category}): depth point {excess.max():.4f} m outside"
    # No two boxes intersect, except an object resting on a support surface inside its carrier's hull
    # (pillows on beds and sofas); those must not intersect the carrier's parts.
    kept = scene.kept
    for a in range(len(rec.objects)):
        for b in range(a + 1, len(rec.objects)):
            pa, pb = scene.objects[kept[a]], scene.objects[kept[b]]
            carried = pa.parent == kept[b] or pb.parent == kept[a]
            if not carried:
                assert not _boxes_overlap(rec.objects[a].box3d, rec.objects[b].box3d), (
                    f"seed {rec.image_id}: {rec.objects[a].category} and {rec.objects[b].category} intersect")
            else:
                for qa in _part_boxes(pa):
                    for qb in _part_boxes(pb):
                        assert not _boxes_overlap(qa, qb), f"seed {rec.image_id}: parts of a carried object intersect"
    return len(rec.objects)


def test_ground_truth_matches_pixels_for_hundreds_of_scenes():
    total = ignored = 0
    for seed in range(NUM_SMALL_SCENES):
        scene = build_scene(seed, SMALL)
        total += check_scene(scene)
        ignored += sum(o.ignore for o in scene.record.objects)
    assert total > 3 * NUM_SMALL_SCENES  # scenes are populated
    assert ignored < 0.5 * total


@pytest.mark.parametrize("seed", [1000, 1001, 1002])
def test_ground_truth_at_full_resolution(seed):
    scene = build_scene(seed, SynthConfig(size=(640, 480)))
    assert check_scene(scene) >= 1


def test_native_sensor_sizes_and_camera_ranges():
    sizes, pitches = set(), []
    rng = np.random.Generator(np.random.PCG64(0))
    for _ in range(300):
        cam = sample_camera(rng, SynthConfig(size=None))
        sizes.add((cam.width, cam.height, round(float(cam.K[0, 0]), 1)))
        assert -math.radians(5) - 1e-9 <= cam.pitch <= math.radians(35) + 1e-9
        assert abs(cam.roll) <= math.radians(6) + 1e-9
        assert 0.8 <= cam.elevation <= 1.8
        pitches.append(cam.pitch)
        np.testing.assert_allclose(cam.R @ np.array([0.0, 1.0, 0.0]),
                                   [-math.sin(cam.roll) * math.cos(cam.pitch), math.cos(cam.roll) * math.cos(cam.pitch),
                                    math.sin(cam.pitch)], atol=1e-12)
    assert (640, 480, 518.9) in sizes and (730, 530, 529.5) in sizes
    assert np.mean(np.asarray(pitches) > 0) > 0.8  # mostly looking down


def test_requested_size_scales_intrinsics():
    rec = build_scene(7, SynthConfig(size=(320, 240))).record
    assert rec.image.shape == (240, 320, 3)
    native = build_scene(7, SynthConfig(size=None)).record
    sx = 320 / native.width
    np.testing.assert_allclose(rec.K[0, 0], native.K[0, 0] * sx)
    np.testing.assert_allclose(rec.K[0, 2], sx * (native.K[0, 2] + 0.5) - 0.5)

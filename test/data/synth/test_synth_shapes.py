"""SynthRooms ray casting of curved part shapes: silhouettes, depth and normals against the analytic solids."""
from __future__ import annotations

import math

import numpy as np
import pytest

from perspectivenet_core.data.synth import palettes as P
from perspectivenet_core.data.synth.camera import Camera
from perspectivenet_core.data.synth.parts import BOX, CONE, CYLINDER, CYLINDER_X, CYLINDER_Z, ROUNDED
from perspectivenet_core.data.synth.placement import Room
from perspectivenet_core.data.synth.render import PartTable, RoomLook, cast
from perspectivenet_core.data.synth.shade import SurfaceTable, _curved_normals, _rows

#: A long lens (f = 8000 px at 40 m: 200 px a metre) so silhouettes are nearly orthographic.
SIZE, FOCAL, DIST = 201, 8000.0, 40.0
HALF = (0.2025, 0.3025, 0.25)  # 81 × 121 px from the front: edges between pixel centres
FRONT = np.eye(3)  # looking along L's +z
DOWN = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # looking along L's +y (down)


def _camera(R: np.ndarray) -> Camera:
    K = np.array([[FOCAL, 0.0, SIZE // 2], [0.0, FOCAL, SIZE // 2], [0.0, 0.0, 1.0]])
    return Camera("test", SIZE, SIZE, K, 0.0, 0.0, 1.5, R)


def _table(shape: int, param: float, centre, yaw: float = 0.0) -> PartTable:
    return PartTable(np.array([centre], dtype=np.float64), np.array([HALF]), np.array([yaw]), np.array([0]),
                     np.array([P.PLASTIC], np.int32), np.ones((1, 3), np.float32), np.zeros(1, np.float32),
                     np.array([shape], np.int8), np.array([param], np.float32))


def _front(shape: int, param: float = 0.0, yaw: float = 0.0):
    cam = _camera(FRONT)
    room = Room(0.0, -5.0, 5.0, -1.0, 60.0, 1.5, -1.5)
    table = _table(shape, param, (0.0, 0.0, DIST), yaw)
    d = cam.ray_directions()
    return cast(cam, room, table, 1, d), d, table, room


def _above(shape: int, param: float):
    cam = _camera(DOWN)
    room = Room(0.0, -5.0, 5.0, -5.0, 5.0, 60.0, -1.5)
    table = _table(shape, param, (0.0, DIST, 0.0), 0.3)
    return cast(cam, room, table, 1, cam.ray_directions())


def _px(area_m2: float, dist: float) -> float:
    """Pixels covered by an area (m²) facing the camera at ``dist``."""
    return area_m2 * (FOCAL / dist) ** 2


@pytest.mark.parametrize("shape, param, share", [
    (BOX, 0.0, 1.0), (CYLINDER, 0.0, 1.0), (CYLINDER_X, 0.0, 1.0), (ROUNDED, 1.0, math.pi / 4),
    (CONE, 0.5, 0.75), (CONE, 2.0, 0.75), (CYLINDER_Z, 0.0, math.pi / 4)])
def test_front_silhouette_matches_the_analytic_solid(shape, param, share):
    ray, *_ = _front(shape, param)
    a, b, c = HALF
    # The silhouette of each solid seen (nearly orthographically) from the front, at its widest depth.
    dist = DIST - c if shape in (BOX, CYLINDER_Z) else DIST
    expected = share * _px(4 * a * b, dist)
    assert ray.unoccluded[0] == (ray.part == 0).sum()
    assert ray.unoccluded[0] == pytest.approx(expected, rel=0.02)


def test_rounded_area_shrinks_from_box_to_ellipsoid():
    areas = [_front(ROUNDED, r)[0].unoccluded[0] for r in (0.0, 0.4, 0.8, 1.0)]
    assert areas[0] == _front(BOX)[0].unoccluded[0]
    assert areas[0] >= areas[1] > areas[2] > areas[3]


@pytest.mark.parametrize("shape, param, depth", [
    (CYLINDER, 0.0, DIST - HALF[2]), (ROUNDED, 1.0, DIST - HALF[2]), (CYLINDER_X, 0.0, DIST - HALF[2]),
    (CONE, 0.5, DIST - 0.75 * HALF[2]), (CONE, 2.0, DIST - 0.75 * HALF[2])])
def test_centre_depth_is_the_analytic_distance(shape, param, depth):
    ray, *_ = _front(shape, param)
    assert ray.depth[SIZE // 2, SIZE // 2] == pytest.approx(depth, abs=1e-4)
    assert ray.curved[SIZE // 2 + 10, SIZE // 2 + 10]  # off the line where the solid touches its box


def test_rounded_depth_off_centre_follows_the_ellipsoid():
    ray, d, *_ = _front(ROUNDED, 1.0)
    u = SIZE // 2 + 20  # x = 0.1 m: the ellipsoid's surface, solved exactly along that ray
    ox, oz = d[0, SIZE // 2, u], d[2, SIZE // 2, u]
    a, c = HALF[0], HALF[2]
    # (t·ox / a)² + ((t·oz − DIST) / c)² = 1
    A, B, C = (ox / a) ** 2 + (oz / c) ** 2, -2 * oz * DIST / c ** 2, (DIST / c) ** 2 - 1
    t = (-B - math.sqrt(B * B - 4 * A * C)) / (2 * A)
    assert ray.depth[SIZE // 2, u] == pytest.approx(t * oz, abs=1e-4)


@pytest.mark.parametrize("param", [0.5, 0.05])
def test_cone_from_above_shows_its_bottom_outline_and_a_flat_top(param):
    ray = _above(CONE, param)
    a, b, c = HALF
    assert ray.unoccluded[0] == pytest.approx(_px(math.pi * a * c, DIST + b), rel=0.03)
    flat = int(((ray.part == 0) & ~ray.curved).sum())
    assert flat == pytest.approx(_px(math.pi * a * c * param ** 2, DIST - b), rel=0.1, abs=3)
    assert ray.depth[SIZE // 2, SIZE // 2] == pytest.approx(DIST - b, abs=1e-4)


@pytest.mark.parametrize("shape, param", [(CYLINDER, 0.0), (ROUNDED, 1.0), (ROUNDED, 0.4), (CONE, 0.5),
                                          (CONE, 2.0), (CYLINDER_X, 0.0), (CYLINDER_Z, 0.0)])
def test_curved_normals_are_unit_and_face_the_camera(shape, param):
    ray, d, table, room = _front(shape, param, yaw=0.5)
    look = RoomLook(np.ones((6, 3), np.float32), (P.WALL,) * 4 + (P.FLOOR_TILES, P.CEILING), 0.0)
    st = SurfaceTable.build(table, room, look)
    k = ray.part.ravel().astype(np.intp)
    k[k < 0] = 1
    p = (d * ray.depth[None]).reshape(3, -1)
    c = _rows(st.centre, k)
    cy, sy = np.take(st.cos, k), np.take(st.sin, k)
    q = np.stack([cy * (p[0] - c[0]) - sy * (p[2] - c[2]), p[1] - c[1], sy * (p[0] - c[0]) + cy * (p[2] - c[2])])
    normal, axis = np.zeros((3, k.size), np.float32), np.zeros(k.size, np.intp)
    _curved_normals(normal, axis, q, k, ray.curved.ravel(), st)
    ci = np.flatnonzero(ray.curved.ravel())
    assert len(ci) > 100
    n = normal[:, ci]
    np.testing.assert_allclose(np.linalg.norm(n, axis=0), 1.0, atol=1e-5)
    assert (np.einsum("ij,ij->j", n, d.reshape(3, -1)[:, ci]) < 0).all()
    if shape == CYLINDER:  # horizontal normals on a vertical cylinder
        np.testing.assert_allclose(n[1], 0.0, atol=1e-6)

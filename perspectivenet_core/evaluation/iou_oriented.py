"""Exact IoU of arbitrarily oriented 3D boxes (Omni3D's ``box3d_overlap``, without pytorch3d).

Convention::

    box        = centre c (3,), full extents s = (dx, dy, dz) along its own axes,
                 rotation R (3, 3) whose columns are the box's x, y, z axes
    corner     = c + R · (sx·dx/2, sy·dy/2, sz·dz/2)    (docs/design.md's corner signs)
    from_level = (cx, cy, cz, dx, dy, dz, yaw) in L → c, s, R = R_y(yaw): the same
                 box as iou.iou3d sees; any frame works as long as both boxes share it

The intersection I of two boxes is a convex polyhedron whose boundary is made of
A's faces clipped by B's six half-spaces and B's faces clipped by A's. By the
divergence theorem ``vol(I) = ⅓ Σ_faces (p_f · S_f)``, where ``S_f`` is the outward
area vector of a clipped face (``½ Σ v_i × v_{i+1}``) and ``p_f`` any point of its
plane (the face's centre). Each face is clipped by Sutherland–Hodgman against six
planes in fixed-size arrays (at most 4 + 6 vertices for a convex polygon; padded by
repeating the last vertex, which adds no area), vectorised over pairs and faces.

A face lying in a plane of the other box (touching or shared faces) is counted once:
A's face if both outward normals point the same way (a shared boundary), neither if
they point opposite ways (the boxes only touch), as in iou.py's footprint rule.
Boxes of zero volume, or whose rotation is not one (|R·Rᵀ − I| > ROTATION_TOL or det R < 0),
have IoU 0 (Omni3D sets the IoU of invalid boxes to 0 as well); a near-rotation within the
tolerance (float32 or rounded R_cam) is replaced by its nearest rotation first, so that the
faces and the half-spaces clipped against describe the same box.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import rot_y

#: Points closer than this (metres) to a plane lie on it.
PLANE_TOL = 1e-9
#: Face and plane normals whose cosine exceeds this (in magnitude) are parallel.
PARALLEL_COS = 1.0 - 1e-12
#: Max |R·Rᵀ − I| (and det R > 0) for a valid rotation: the results reader's tolerance, so that float32 or
#: rounded R_cam values accepted there are scored (as their nearest rotation) rather than as 0.
ROTATION_TOL = 1e-3
#: Rotations further than this from orthonormal are replaced by the nearest one before clipping.
ORTHONORMAL_TOL = 1e-12
#: Vertex slots of a clipped face at most: 4 + one per clipping plane, with spare room for round-off.
MAX_VERTICES = 16
#: Intersections below this fraction of the smaller volume are round-off (touching boxes): 0.
VOLUME_TOL = 1e-12
#: Box pairs processed at once (bounds the temporary arrays to some tens of MB).
CHUNK = 1 << 10


def _face_table() -> tuple[np.ndarray, np.ndarray]:
    """Unit-box faces: vertex signs (6, 4, 3), counter-clockwise seen from outside, and outward normals (6, 3).

    Face ``2k`` is ``+e_k``, face ``2k + 1`` is ``−e_k``.
    """
    verts, normals = [], []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3  # e_i × e_j = e_k
        for sign in (1.0, -1.0):
            quad = []
            for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[k], p[i], p[j] = sign, u, v
                quad.append(p)
            verts.append(quad if sign > 0 else quad[::-1])
            n = np.zeros(3)
            n[k] = sign
            normals.append(n)
    return np.array(verts), np.array(normals)


FACE_SIGNS, FACE_NORMALS = _face_table()


@dataclass(frozen=True)
class OrientedBoxes:
    """N oriented boxes in one frame.

    center (np.ndarray[N, 3]) metres; size (np.ndarray[N, 3]) full extents (dx, dy, dz) along
    the box's own axes; rotation (np.ndarray[N, 3, 3]): columns = the box's x, y, z axes.
    """

    center: np.ndarray
    size: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        c, s, R = (np.asarray(x, dtype=np.float64) for x in (self.center, self.size, self.rotation))
        n = len(c)
        if c.shape != (n, 3) or s.shape != (n, 3) or R.shape != (n, 3, 3):
            raise ValueError(f"OrientedBoxes needs center (N, 3), size (N, 3), rotation (N, 3, 3); "
                             f"got {c.shape}, {s.shape}, {R.shape}")
        for name, x in (("center", c), ("size", s), ("rotation", R)):
            if not np.isfinite(x).all():
                raise ValueError(f"OrientedBoxes.{name} contains NaN or infinity")
        if (s < 0).any():
            raise ValueError(f"OrientedBoxes.size has negative extents (rows {np.nonzero((s < 0).any(1))[0][:10]})")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "size", s)
        object.__setattr__(self, "rotation", R)

    @classmethod
    def from_level(cls, boxes: np.ndarray) -> "OrientedBoxes":
        """Gravity-aligned boxes ``(cx, cy, cz, dx, dy, dz, yaw)`` (N, 7): R = R_y(yaw), in the boxes' frame."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
        return cls(b[:, :3], b[:, 3:6], np.asarray(rot_y(b[:, 6]), dtype=np.float64).reshape(-1, 3, 3))

    def __len__(self) -> int:
        return len(self.center)

    def __getitem__(self, idx) -> "OrientedBoxes":
        return OrientedBoxes(self.center[idx], self.size[idx], self.rotation[idx])

    def corners(self) -> np.ndarray:
        """Corners (N, 8, 3) in docs/design.md's order a … h."""
        from ..geometry import CORNER_SIGNS

        signs = np.asarray(CORNER_SIGNS, dtype=np.float64)
        local = signs[None] * self.size[:, None] / 2
        return self.center[:, None] + local @ self.rotation.transpose(0, 2, 1)

    def valid(self) -> np.ndarray:
        """(N,) bool: positive volume and a proper rotation."""
        R = self.rotation
        ortho = np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max((1, 2)) <= ROTATION_TOL
        return (self.size > 0).all(1) & ortho & (np.linalg.det(R) > 0)


def _clip(poly: np.ndarray, count: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland–Hodgman: keep the part of each polygon where the plane function ``s ≤ 0``.

    Args:
        poly (np.ndarray[Q, W, 3]): vertices; slots ≥ count repeat the last vertex.
        count (np.ndarray[Q] int): vertices in use. s (np.ndarray[Q, W]): plane function per vertex.

    Returns:
        (poly (np.ndarray[Q, W', 3]), count) of the clipped polygons, same layout, W' ≤ MAX_VERTICES.
    """
    Q, W = s.shape
    s_next = np.roll(s, -1, axis=1)
    keep = (s <= 0) & (np.arange(W)[None] < count[:, None])
    # Strict sign change only: a vertex on the plane is kept once and never doubled.
    cross = ((s < 0) & (s_next > 0)) | ((s > 0) & (s_next < 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, s / np.where(cross, s - s_next, 1.0), 0.0)
    inter = poly + t[..., None] * (np.roll(poly, -1, axis=1) - poly)
    cand = np.stack([poly, inter], axis=2).reshape(Q, 2 * W, 3)
    valid = np.stack([keep, cross], axis=2).reshape(Q, 2 * W)
    new_count = np.minimum(valid.sum(1), MAX_VERTICES)
    width = max(int(new_count.max(initial=1)), 1)
    pos = np.cumsum(valid, axis=1) - 1
    qi, slot = np.nonzero(valid & (pos < width))
    out = np.empty((Q, width, 3))
    out[qi, pos[qi, slot]] = cand[qi, slot]
    pad = np.minimum(np.arange(width)[None], np.maximum(new_count - 1, 0)[:, None])
    out = np.take_along_axis(out, pad[..., None], axis=1)
    out[new_count == 0] = 0.0
    return out, new_count


def _pad(poly: np.ndarray, width: int) -> np.ndarray:
    """Widen (Q, W, 3) polygons to ``width`` slots by repeating the last slot."""
    if poly.shape[1] >= width:
        return poly
    return np.concatenate([poly, np.repeat(poly[:, -1:], width - poly.shape[1], axis=1)], 1)


def _intersection_volume(ha: np.ndarray, c: np.ndarray, R: np.ndarray, hb: np.ndarray) -> np.ndarray:
    """Volume of A ∩ B with A = the axis-aligned box ``|x_k| ≤ ha_k`` and B = (centre c, rotation R, half extents hb).

    Args:
        ha, c, hb (np.ndarray[P, 3]), R (np.ndarray[P, 3, 3]): B in A's frame.

    Returns:
        np.ndarray[P] (≥ 0).
    """
    P = len(ha)
    # Faces of both boxes in A's frame: vertices (P, 12, 4, 3), outward normals and centres (P, 12, 3).
    verts_a = FACE_SIGNS[None] * ha[:, None, None]
    verts_b = c[:, None, None] + (FACE_SIGNS[None] * hb[:, None, None]) @ R.transpose(0, 2, 1)[:, None]
    normals_b = FACE_NORMALS[None] @ R.transpose(0, 2, 1)  # (P, 6, 3)
    centres_a = FACE_NORMALS[None] * ha[:, None]
    centres_b = c[:, None] + (FACE_NORMALS[None] * hb[:, None]) @ R.transpose(0, 2, 1)
    normals_a = np.broadcast_to(FACE_NORMALS[None], (P, 6, 3))
    poly = np.concatenate([verts_a, verts_b], 1)
    face_normal = np.concatenate([normals_a, normals_b], 1)
    face_centre = np.concatenate([centres_a, centres_b], 1)
    # Clipping planes n·x ≤ d: B's planes for A's faces, A's planes for B's faces.
    plane_n = np.concatenate([np.broadcast_to(normals_b[:, None], (P, 6, 6, 3)),
                              np.broadcast_to(normals_a[:, None], (P, 6, 6, 3))], 1)  # (P, 12 faces, 6 planes, 3)
    d_b = np.einsum("pmk,pmk->pm", normals_b, centres_b)
    d_a = np.repeat(ha, 2, axis=1)  # face 2k: +e_k, 2k + 1: −e_k, both at distance ha_k
    plane_d = np.concatenate([np.broadcast_to(d_b[:, None], (P, 6, 6)), np.broadcast_to(d_a[:, None], (P, 6, 6))], 1)
    keep_shared = np.repeat([True, False], 6)  # A's faces keep a shared boundary, B's do not

    Q = P * 12
    polys = poly.reshape(Q, 4, 3)
    count = np.full(Q, 4)
    cos = np.einsum("pfk,pfmk->pfm", face_normal, plane_n)  # (P, 12, 6)
    s_centre = np.einsum("pfk,pfmk->pfm", face_centre, plane_n) - plane_d
    parallel = np.abs(cos) > PARALLEL_COS
    on_plane = parallel & (np.abs(s_centre) <= PLANE_TOL)
    shared_inside = (cos > 0) & keep_shared[None, :, None]
    for m in range(6):
        n = plane_n[:, :, m].reshape(Q, 3)
        s = np.einsum("qvk,qk->qv", polys, n) - plane_d[:, :, m].reshape(Q, 1)
        # A face parallel to the plane is wholly on one side: its centre decides, and on the plane the rule above.
        flat = np.where(on_plane[:, :, m], np.where(shared_inside[:, :, m], -1.0, 1.0), s_centre[:, :, m]).reshape(Q)
        s = np.where(parallel[:, :, m].reshape(Q, 1), flat[:, None], s)
        used = np.arange(polys.shape[1])[None] < count[:, None]
        (rows,) = np.nonzero(((s > 0) & used).any(1))  # only polygons reaching outside the plane change
        if len(rows):
            clipped, count[rows] = _clip(polys[rows], count[rows], s[rows])
            polys = _pad(polys, clipped.shape[1])
            polys[rows] = _pad(clipped, polys.shape[1])
    area = 0.5 * np.cross(polys, np.roll(polys, -1, axis=1)).sum(1)  # (Q, 3) outward area vectors
    volume = np.einsum("qk,qk->q", face_centre.reshape(Q, 3), area).reshape(P, 12).sum(1) / 3.0
    return np.clip(volume, 0.0, None)


def _nearest_rotation(R: np.ndarray) -> np.ndarray:
    """The rotations (P, 3, 3) nearest to near-rotations (polar factor ``U·Vᵀ``): faces and half-spaces agree."""
    off = np.abs(R @ R.transpose(0, 2, 1) - np.eye(3)).max((1, 2)) > ORTHONORMAL_TOL
    if not off.any():
        return R
    out = R.copy()
    U, _, Vt = np.linalg.svd(R[off])
    out[off] = U @ Vt
    return out


def _iou_of_pairs(a: OrientedBoxes, b: OrientedBoxes) -> np.ndarray:
    """The IoU of pairs ``(a[i], b[i])`` (same length P): np.ndarray[P]."""
    P = len(a)
    out = np.zeros(P)
    vol_a, vol_b = a.size.prod(1), b.size.prod(1)
    reach = np.linalg.norm(a.size, axis=1) / 2 + np.linalg.norm(b.size, axis=1) / 2
    near = np.linalg.norm(a.center - b.center, axis=1) < reach
    (cand,) = np.nonzero(near & a.valid() & b.valid())
    # B in A's frame; then the separating-axis test on the 6 face normals drops most disjoint pairs.
    Ra_t = _nearest_rotation(a.rotation[cand]).transpose(0, 2, 1)
    c_all = np.einsum("pij,pj->pi", Ra_t, b.center[cand] - a.center[cand])
    R_all = Ra_t @ _nearest_rotation(b.rotation[cand])
    ha_all, hb_all = a.size[cand] / 2, b.size[cand] / 2
    absR = np.abs(R_all)
    apart = (np.abs(c_all) > ha_all + np.einsum("pkj,pj->pk", absR, hb_all)).any(1) | \
        (np.abs(np.einsum("pkj,pk->pj", R_all, c_all)) > hb_all + np.einsum("pkj,pk->pj", absR, ha_all)).any(1)
    keep = np.nonzero(~apart)[0]
    for s in range(0, len(keep), CHUNK):
        k = keep[s:s + CHUNK]
        i = cand[k]
        inter = _intersection_volume(ha_all[k], c_all[k], R_all[k], hb_all[k])
        smaller = np.minimum(vol_a[i], vol_b[i])
        inter = np.where(inter <= VOLUME_TOL * smaller, 0.0, np.minimum(inter, smaller))
        union = vol_a[i] + vol_b[i] - inter
        out[i] = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return np.clip(out, 0.0, 1.0)


def iou3d_oriented_paired(boxes_a: OrientedBoxes, boxes_b: OrientedBoxes) -> np.ndarray:
    """Exact 3D IoU of the pairs ``(boxes_a[i], boxes_b[i])`` of oriented boxes in one frame.

    Returns:
        np.ndarray[P] float64 in [0, 1]; 0 where either box is invalid (zero volume, not a rotation).
    """
    if len(boxes_a) != len(boxes_b):
        raise ValueError(f"iou3d_oriented_paired needs as many boxes on each side; got {len(boxes_a)} and "
                         f"{len(boxes_b)}")
    return _iou_of_pairs(boxes_a, boxes_b)


def iou3d_oriented(boxes_a: OrientedBoxes, boxes_b: OrientedBoxes) -> np.ndarray:
    """Exact 3D IoU of every pair of oriented boxes in one frame.

    Args:
        boxes_a (N boxes), boxes_b (M boxes): :class:`OrientedBoxes`.

    Returns:
        np.ndarray[N, M] float64 in [0, 1]; 0 where either box is invalid.

    >>> cube = OrientedBoxes.from_level(np.array([[0.0, 0.0, 5.0, 1.0, 1.0, 1.0, 0.0]]))
    >>> half = OrientedBoxes.from_level(np.array([[0.0, 0.5, 5.0, 1.0, 1.0, 1.0, 0.0]]))
    >>> round(float(iou3d_oriented(cube, half)[0, 0]), 12)  # half the cube shared: ½ / (2 − ½)
    0.333333333333
    """
    N, M = len(boxes_a), len(boxes_b)
    out = np.zeros((N, M))
    if N == 0 or M == 0:
        return out
    # Only pairs whose circumscribed spheres meet can intersect; valid boxes only.
    reach = np.linalg.norm(boxes_a.size, axis=1)[:, None] / 2 + np.linalg.norm(boxes_b.size, axis=1)[None] / 2
    gap = np.linalg.norm(boxes_a.center[:, None] - boxes_b.center[None], axis=-1)
    ii, jj = np.nonzero((gap < reach) & boxes_a.valid()[:, None] & boxes_b.valid()[None])
    out[ii, jj] = _iou_of_pairs(boxes_a[ii], boxes_b[jj])
    return out

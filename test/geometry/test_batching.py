"""Batched calls equal a per-item loop: boxes (B, N, 7) with cameras pitch (B, 1), K (B, 1, 3, 3)."""
import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from geometry_strategies import FAST, scenes
from perspectivenet_core import geometry as G

B, N = 3, 4
#: Each example runs B·N single-box calls; fewer examples keep the loop tests fast.
LOOP = settings(FAST, max_examples=30)


@st.composite
def batches(draw):
    """B scenes of N boxes each, one camera per scene."""
    items = [draw(scenes(n=N)) for _ in range(B)]
    boxes = np.stack([b for b, _, _, _ in items])
    K = np.stack([k for _, k, _, _ in items])[:, None]  # (B, 1, 3, 3)
    pitch = np.array([[p] for _, _, p, _ in items])  # (B, 1)
    roll = np.array([[r] for _, _, _, r in items])
    return boxes, K, pitch, roll


@LOOP
@given(batch=batches())
def test_perspective_points_batched_equals_loop(batch):
    boxes, K, pitch, roll = (torch.from_numpy(a) for a in batch)
    out = G.perspective_points(boxes, K, pitch, roll)
    assert out.shape == (B, N, 9, 2)
    for b in range(B):
        per_image = G.perspective_points(boxes[b], K[b, 0], pitch[b, 0], roll[b, 0])  # (N, 7), scalar camera
        torch.testing.assert_close(out[b], per_image, rtol=1e-12, atol=1e-9)
        for n in range(N):
            torch.testing.assert_close(out[b, n], G.perspective_points(boxes[b, n], K[b, 0], pitch[b, 0], roll[b, 0]),
                                       rtol=1e-12, atol=1e-9)


@LOOP
@given(batch=batches())
def test_box_corners_and_points_batched_equal_loop(batch):
    boxes = torch.from_numpy(batch[0])
    corners, points = G.box_corners(boxes), G.box_points(boxes)
    assert corners.shape == (B, N, 8, 3) and points.shape == (B, N, 9, 3)
    for b in range(B):
        for n in range(N):
            torch.testing.assert_close(corners[b, n], G.box_corners(boxes[b, n]), rtol=0, atol=1e-12)
            torch.testing.assert_close(points[b, n], G.box_points(boxes[b, n]), rtol=0, atol=1e-12)


@LOOP
@given(batch=batches())
def test_backproject_and_omni3d_batched_equal_loop(batch):
    boxes, K, pitch, roll = (torch.from_numpy(a) for a in batch)
    uv = G.perspective_points(boxes, K, pitch, roll)[..., 0, :]  # (B, N, 2)
    distance = boxes[..., :3].norm(dim=-1)  # (B, N)
    centres = G.backproject(uv, distance, K, pitch, roll)
    torch.testing.assert_close(centres, boxes[..., :3], rtol=0, atol=1e-9)
    omni = G.box3d_to_omni3d(boxes, pitch, roll)
    for b in range(B):
        torch.testing.assert_close(centres[b], G.backproject(uv[b], distance[b], K[b, 0], pitch[b, 0], roll[b, 0]))
        for got, want in zip(omni, G.box3d_to_omni3d(boxes[b], pitch[b, 0], roll[b, 0])):
            torch.testing.assert_close(got[b], want)

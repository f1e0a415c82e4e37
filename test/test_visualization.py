"""draw_detections: what it draws lands where the geometry says, and bad input is refused by name."""
import numpy as np
import pytest

from perspectivenet_core import geometry as G
from perspectivenet_core.visualization import (
    POINT_COLORS, default_font_scale, default_thickness, draw_detections,
)

H, W = 240, 320
K = np.array([[300.0, 0.0, 159.5], [0.0, 300.0, 119.5], [0.0, 0.0, 1.0]])
BOX = np.array([[0.0, 0.2, 3.0, 1.2, 0.9, 1.0, 0.5]])
RED = (255, 0, 0)


def _points():
    return G.perspective_points(BOX, K, np.array(0.15), np.array(0.0))


def test_points_are_drawn_at_their_pixels_in_their_index_colour():
    pts = _points()
    image = np.zeros((H, W, 3), np.uint8)
    out = draw_detections(image, points=pts, colors=[RED], point_ids=False)
    assert not image.any(), "the input image must not be modified"
    assert out.shape == image.shape and out.dtype == np.uint8
    for i, (u, v) in enumerate(pts[0]):
        np.testing.assert_allclose(out[int(round(v)), int(round(u))], POINT_COLORS[i], atol=40,
                                   err_msg=f"point {i} at ({u:.1f}, {v:.1f})")


def test_the_twelve_edges_join_the_corners():
    pts = _points()[0]
    out = draw_detections(np.zeros((H, W, 3), np.uint8), points=pts[None], colors=[RED], point_ids=False)
    for i, j in G.EDGES:  # point i + 1 is corner i
        mid = (pts[i + 1] + pts[j + 1]) / 2
        u, v = int(round(mid[0])), int(round(mid[1]))
        assert out[v - 1:v + 2, u - 1:u + 2, 0].max() > 120, f"edge {G.CORNER_ORDER[i]}{G.CORNER_ORDER[j]} not drawn"
    # Nothing is drawn far from the box (the image stays blank outside its 2D extent + margin).
    x1, y1 = pts.min(0) - 12
    x2, y2 = pts.max(0) + 12
    mask = np.ones((H, W), bool)
    mask[max(0, int(y1)):int(y2), max(0, int(x1)):int(x2)] = False
    assert not out[mask].any()


def test_boxes2d_and_labels():
    box = np.array([[40.0, 60.0, 200.0, 180.0]])
    out = draw_detections(np.zeros((H, W, 3), np.uint8), boxes2d=box, labels=["chair 0.93"], colors=[RED])
    assert out[120, 40, 0] > 100 and out[120, 200, 0] > 100  # left and right sides
    assert not out[120, 120].any()  # inside stays untouched
    assert out[30:58, 40:120, 0].max() == 255  # the label's background, above the box


def test_non_finite_and_far_away_points_are_skipped_or_clipped():
    pts = _points().copy()
    pts[0, 3] = np.nan
    pts[0, 5] = [1e12, -1e12]  # a corner behind the camera projects far away
    out = draw_detections(np.zeros((H, W, 3), np.uint8), np.array([[np.inf, 0, 1, 1]]), pts, ["x"], [RED])
    assert out.any()


def test_empty_inputs_give_a_copy():
    image = np.full((H, W, 3), 7, np.uint8)
    out = draw_detections(image, boxes2d=np.zeros((0, 4)), points=np.zeros((0, 9, 2)), labels=[])
    assert (out == image).all() and out is not image
    # the node's overlay of a frame without detections passes an empty colour list too
    out = draw_detections(image, boxes2d=np.zeros((0, 4)), points=np.zeros((0, 9, 2)), labels=[], colors=[])
    assert (out == image).all()


def test_scale_grows_with_the_image():
    assert default_thickness(480, 640) == 2 and default_thickness(60, 80) == 1
    assert default_thickness(960, 1280) == 4
    assert default_font_scale(960, 1280) > default_font_scale(480, 640) >= 0.3


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(image_rgb=np.zeros((H, W), np.uint8)), "image_rgb"),
        (dict(image_rgb=np.zeros((H, W, 3), np.float32)), "image_rgb"),
        (dict(points=np.zeros((2, 8, 2))), "points"),
        (dict(boxes2d=np.zeros((2, 5))), "boxes2d"),
        (dict(boxes2d=np.zeros((2, 4)), labels=["a"]), "labels"),
        (dict(boxes2d=np.zeros((1, 4)), colors=[(300, 0, 0)]), "colors"),
    ],
)
def test_bad_input_names_the_argument(kwargs, name):
    kwargs.setdefault("image_rgb", np.zeros((H, W, 3), np.uint8))
    with pytest.raises(ValueError, match=name):
        draw_detections(**kwargs)

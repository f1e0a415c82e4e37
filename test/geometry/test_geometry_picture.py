"""The reviewer's picture (a checkout tool): `tools/geometry_picture.py --out PATH.png` works.

The command's ``main(argv)`` runs in-process (a subprocess would spend most of its time
importing torch again on the shared test machine).
"""
import sys
from pathlib import Path

import cv2
import numpy as np

from perspectivenet_core import geometry as G

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import geometry_picture as picture  # noqa: E402


def test_command_writes_the_picture(tmp_path):
    out = tmp_path / "sub" / "geometry.png"
    assert picture.main(["--out", str(out)]) == out
    image = cv2.imread(str(out), cv2.IMREAD_COLOR)
    assert image is not None, f"{out} is not a readable PNG"
    assert image.shape == (480, 640, 3)
    background = np.array(picture.BACKGROUND[::-1])  # BGR on disk
    drawn = (np.abs(image.astype(int) - background).sum(-1) > 30).mean()
    assert 0.03 < drawn < 0.6, f"{drawn:.1%} of the pixels differ from the background"
    # Each box's centre (perspective point 0, white) is where the geometry projects it.
    boxes, _ = picture.scene()
    centres = G.perspective_points(boxes, picture.K, np.array(picture.PITCH), np.array(picture.ROLL))[:, 0]
    for u, v in centres:
        assert 0 <= u < 640 and 0 <= v < 480
        assert image[int(round(v)), int(round(u))].min() > 200, f"no centre point drawn at ({u:.0f}, {v:.0f})"


def test_every_box_is_in_view():
    boxes, labels = picture.scene()
    assert len(labels) == len(boxes) >= 3 and len(set(np.round(boxes[:, 6], 3))) == len(boxes)  # different yaws
    pts = G.perspective_points(boxes, picture.K, np.array(picture.PITCH), np.array(picture.ROLL))
    assert ((pts[..., 0] > 0).all() and (pts[..., 0] < 639).all()
            and (pts[..., 1] > 0).all() and (pts[..., 1] < 479).all())
    np.testing.assert_allclose(G.box_corners(boxes)[:, list(G.BOTTOM_FACE), 1], picture.CAMERA_HEIGHT)  # on the floor

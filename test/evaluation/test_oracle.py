"""The oracle study (evaluation/oracle.py): a quantity replaced by the ground truth restores what it broke."""
from __future__ import annotations

import numpy as np
import pytest

from perspectivenet_core.evaluation.config import EvalConfig
from perspectivenet_core.evaluation.oracle import QUANTITIES, markdown_table, oracle_study, replace
from perspectivenet_core.evaluation.predictions import as_image_predictions
from perspectivenet_core.evaluation.testing import dets, random_scene


def _scenes(n: int = 12):
    rng = np.random.default_rng(0)
    return [random_scene(rng, i, 4) for i in range(n)]


def _broken(gt, *, yaw: float = 0.0, distance: float = 1.0):
    """GT boxes as detections with the yaw turned and the centre pushed along its ray."""
    out = {}
    for rec in gt:
        boxes = np.array([o.box3d for o in rec.objects])
        boxes[:, 6] += yaw
        boxes[:, :3] *= distance
        out[rec.image_id] = dets([o.category for o in rec.objects], boxes, np.linspace(1.0, 0.5, len(boxes)),
                                 pitch=rec.pitch, roll=rec.roll)
    return out


@pytest.mark.parametrize("broken, fixed_by", [(dict(yaw=1.0), "yaw"), (dict(distance=1.35), "distance")])
def test_the_broken_quantity_from_the_ground_truth_restores_the_ap(broken, fixed_by):
    gt = _scenes()
    rows = oracle_study(gt, _broken(gt, **broken), EvalConfig(iou_threshold=0.5))
    assert rows["predicted"]["mAP3D"] < 0.7
    assert rows[f"gt {fixed_by}"]["mAP3D"] == pytest.approx(1.0)
    assert rows["all gt"]["mAP3D"] == pytest.approx(1.0)
    assert rows[f"all gt but {fixed_by}"]["mAP3D"] == pytest.approx(rows["predicted"]["mAP3D"], abs=0.05)
    others = [q for q in QUANTITIES if q not in (fixed_by, "class_box2d", "points")]
    assert all(rows[f"gt {q}"]["mAP3D"] < 0.8 for q in others)
    table = markdown_table(rows)
    assert table.count("\n") == 2 + len(rows) and "| all gt but yaw |" in table


def test_replace_moves_only_matched_detections_and_keeps_the_rest():
    gt = _scenes(2)
    preds = as_image_predictions(_broken(gt, yaw=0.5), gt)
    rec = gt[0]
    p = preds[rec.image_id]
    far = p.select(np.ones(len(p), bool))
    far.boxes2d = far.boxes2d + 5000.0  # matches nothing: stays as predicted
    same = replace(far, rec, QUANTITIES)
    np.testing.assert_array_equal(same.boxes3d, far.boxes3d)
    fixed = replace(p, rec, ("yaw",))
    np.testing.assert_allclose(fixed.boxes3d[:, 6], [o.box3d[6] for o in rec.objects])
    np.testing.assert_array_equal(p.boxes3d[:, 6], np.array([o.box3d[6] for o in rec.objects]) + 0.5)  # not in place
    with pytest.raises(ValueError, match="unknown oracle"):
        replace(p, rec, ("depth",))

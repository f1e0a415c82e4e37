"""An outside reference for AP2D: pycocotools' COCOeval scores the same 2D detections as evaluate().

The evaluation's Omni3D AP2D is COCO's bbox AP (101 recall points, 2D IoU 0.5:0.05:0.95, at
most 100 detections per image and class, small / medium / large by box area). A constructed set
of a few images and classes, crowd-free, with duplicates, misses, false positives, a class without
detections, one image over the 100-detection cap, and tied scores (ties among detections that are
all true or all false positives: where a tie mixes them, COCO's curve depends on the order of the
tied detections and ours by design does not, see ap.py), scored by both, agrees to 1e-6.
"""
from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest
from perspectivenet_core.evaluation.testing import Dets, box_at, make_image

from perspectivenet_core.data.records import ObjectRecord
from perspectivenet_core.evaluation.evaluator import EvalConfig, evaluate

pycocotools = pytest.importorskip("pycocotools")
from pycocotools.coco import COCO  # noqa: E402
from pycocotools.cocoeval import COCOeval  # noqa: E402

CLASSES = ("chair", "table", "sofa", "lamp", "bed")  # lamp: ground truth, no detection
CAPPED = "bed"  # one image over the 100-detection cap
TOL = 1e-6
#: COCOeval.stats order (maxDets 100) and the evaluation's Omni3D summary names.
STATS = ("AP2D", "AP2D@50", "AP2D@75", "AP2D-S", "AP2D-M", "AP2D-L")
TIED_TP, TIED_FP = 0.8125, 0.3125  # scores shared by several detections


def _box(rng, size_range, right: float = 640, bottom: float = 480) -> np.ndarray:
    w, h = rng.uniform(*size_range, 2)
    x, y = rng.uniform(0, right - w), rng.uniform(0, bottom - h)
    return np.array([x, y, x + w, y + h])


def _scene(rng, image_id: int):
    """Ground truth (objects) and detections (class, box, score) of one image."""
    objects, found = [], []
    for k in range(int(rng.integers(3, 7))):
        name = CLASSES[int(rng.integers(4))]
        # small, medium, large areas; above and left of (590, 430), where the false positives go
        box = _box(rng, [(8, 30), (35, 90), (100, 300)][k % 3], 590, 430)
        objects.append(ObjectRecord(category=name, box2d=box, box3d=box_at(0.5 * k, 5.0),
                                    points=np.zeros((9, 2))))
        if name == "lamp":
            continue
        w, h = box[2:] - box[:2]
        for _ in range(int(rng.integers(0, 3))):  # 0: a miss; 2: a duplicate
            found.append((name, box + rng.normal(0, 0.12, 4) * [w, h, w, h], float(rng.uniform(0.05, 1.0))))
    if image_id in (1, 3):  # two more objects, found exactly with one score: tied true positives at every IoU
        for name in ("sofa", "table"):
            box = _box(rng, (40, 120), 590, 430)
            objects.append(ObjectRecord(category=name, box2d=box, box3d=box_at(-1.0, 5.0), points=np.zeros((9, 2))))
            found.append((name, box.copy(), TIED_TP))
    for _ in range(3):  # in the corner no ground truth reaches: tied false positives
        found.append((CLASSES[int(rng.integers(3))], np.array([600.0, 440, 630, 470]) + rng.uniform(-4, 4, 4),
                      TIED_FP))
    if image_id == 2:  # over COCO's 100 detections of one class in one image: the cap leaves out the true one
        box = _box(rng, (40, 120), 590, 430)
        objects.append(ObjectRecord(category=CAPPED, box2d=box, box3d=box_at(-2.0, 5.0), points=np.zeros((9, 2))))
        found.append((CAPPED, box.copy(), 0.5))
        for _ in range(100):
            found.append((CAPPED, np.array([592.0, 432, 610, 450]) + rng.uniform(0, 20, 4), float(rng.uniform(0.6, 1))))
    return objects, found


def _dataset(seed: int = 3, n_images: int = 5):
    rng = np.random.default_rng(seed)
    records, preds = [], {}
    for i in range(n_images):
        objects, found = _scene(rng, i)
        records.append(make_image(i, objects))
        boxes = np.array([b for _, b, _ in found]).reshape(-1, 4)
        preds[i] = Dets([n for n, _, _ in found], np.array([s for _, _, s in found]), boxes,
                        np.zeros((len(found), 9, 2)), np.tile(box_at(0.0, 30.0), (len(found), 1)))
    return records, preds


def _xywh(b: np.ndarray) -> list[float]:
    return [float(b[0]), float(b[1]), float(b[2] - b[0]), float(b[3] - b[1])]


def coco_eval(records, preds) -> COCOeval:
    """The COCOeval (bbox) of the same ground truth and detections."""
    cat = {c: k + 1 for k, c in enumerate(CLASSES)}
    objects = [(rec.image_id, o) for rec in records for o in rec.objects]
    anns = [{"id": k + 1, "image_id": i, "category_id": cat[o.category], "bbox": _xywh(o.box2d),
             "area": float(np.prod(o.box2d[2:] - o.box2d[:2])), "iscrowd": 0} for k, (i, o) in enumerate(objects)]
    gt = COCO()
    gt.dataset = {"images": [{"id": r.image_id, "width": r.width, "height": r.height} for r in records],
                  "categories": [{"id": k, "name": c} for c, k in cat.items()], "annotations": anns}
    results = [{"image_id": i, "category_id": cat[n], "bbox": _xywh(b), "score": float(s)}
               for i, d in preds.items() for n, b, s in zip(d.class_names, d.boxes2d, d.scores)]
    with contextlib.redirect_stdout(io.StringIO()):  # COCO's API prints its progress
        gt.createIndex()
        ev = COCOeval(gt, gt.loadRes(results), "bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    return ev


def test_ap2d_agrees_with_cocoeval():
    records, preds = _dataset()
    ev = coco_eval(records, preds)
    omni3d = evaluate(records, preds)["omni3d"]
    ours = omni3d["summary"]
    for k, name in enumerate(STATS):
        assert ev.stats[k] > 0 and ours[name] == pytest.approx(ev.stats[k], abs=TOL), name
    # Per class: COCO's precision[T, R, K, area, maxDets] at area "all", 100 detections.
    precision = ev.eval["precision"][:, :, :, 0, 2]
    for k, name in enumerate(CLASSES):
        assert omni3d["ranges"]["2d"]["per_class"][name] == pytest.approx(precision[:, :, k].mean(), abs=TOL), name
    assert omni3d["ranges"]["2d"]["per_class"]["lamp"] == 0.0  # ground truth, no detection
    assert omni3d["ranges"]["2d"]["per_class"][CAPPED] == 0.0  # its one true detection is ranked 101st


def test_the_set_exercises_ties_duplicates_and_the_cap():
    records, preds = _dataset()
    scores = np.concatenate([d.scores for d in preds.values()])
    assert (scores == TIED_TP).sum() == 4 and (scores == TIED_FP).sum() >= 6
    assert max(sum(n == CAPPED for n in d.class_names) for d in preds.values()) > 100
    uncapped = evaluate(records, preds, EvalConfig(omni3d_max_dets=1000))["omni3d"]["ranges"]["2d"]["per_class"]
    assert uncapped[CAPPED] > 0.0 == evaluate(records, preds)["omni3d"]["ranges"]["2d"]["per_class"][CAPPED]
    areas = np.array([np.prod(o.box2d[2:] - o.box2d[:2]) for r in records for o in r.objects])
    assert (areas < 32 ** 2).any() and ((areas > 32 ** 2) & (areas < 96 ** 2)).any() and (areas > 96 ** 2).any()

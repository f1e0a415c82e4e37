"""Benchmark of the evaluation: 3D IoU of 1000 × 1000 boxes and a full evaluation of 500 images.

Prints one JSON object. Baselines measured in the same run: shapely 2.x's vectorised
polygon intersection on the same pairs (the reference the tests check against), and the
evaluation's own parts (IoU / matching / reading the results JSON) for the breakdown.
The exact oriented-box IoU (iou_oriented, Omni3D's protocol) is timed beside the
gravity-aligned iou3d on the same gravity-aligned pairs (where both are exact and agree),
on 1000 × 1000 scene-like pairs and on 300 × 300 dense pairs (nearly all overlapping),
and on the same dense pairs tilted by up to 10°.

    .venv/bin/python bench/bench_eval.py [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import shapely
import torch

from perspectivenet_core.evaluation.testing import dets_from_gt, random_scene

from perspectivenet_core.evaluation import evaluate, iou3d, read_predictions, write_predictions
from perspectivenet_core.evaluation.iou_oriented import OrientedBoxes, iou3d_oriented
from perspectivenet_core.geometry import BOTTOM_FACE, box_corners, rot_x, rot_y

#: Boxes per side for the oriented-box IoU timing (it is ~50–90× slower per overlapping pair).
ORIENTED_SIDE = {"scene_like": 1000, "dense": 300}


def random_boxes(rng, n, spread):
    return np.concatenate([rng.uniform(-spread, spread, (n, 3)), rng.uniform(0.2, 2.0, (n, 3)),
                           rng.uniform(-math.pi, math.pi, (n, 1))], 1)


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def shapely_iou3d(a, b):
    fa = shapely.polygons(box_corners(a)[:, list(BOTTOM_FACE)][..., [0, 2]])
    fb = shapely.polygons(box_corners(b)[:, list(BOTTOM_FACE)][..., [0, 2]])
    area = shapely.area(shapely.intersection(fa[:, None], fb[None]))
    h = np.minimum(a[:, None, 1] + a[:, None, 4] / 2, b[None, :, 1] + b[None, :, 4] / 2) - \
        np.maximum(a[:, None, 1] - a[:, None, 4] / 2, b[None, :, 1] - b[None, :, 4] / 2)
    inter = area * np.clip(h, 0, None)
    return inter / (a[:, None, 3:6].prod(-1) + b[None, :, 3:6].prod(-1) - inter)


def oriented_timing(a, b, n, repeat):
    """The oriented-box IoU beside iou3d on the same n × n gravity-aligned pairs, and on tilted copies."""
    rng = np.random.default_rng(1)  # its own stream: the other figures keep their inputs
    a, b = a[:n], b[:n]
    t_gravity, ref = best_of(lambda: iou3d(a, b), repeat)
    oa, ob = OrientedBoxes.from_level(a), OrientedBoxes.from_level(b)
    t_oriented, got = best_of(lambda: iou3d_oriented(oa, ob), repeat)  # same best-of as iou3d: a fair ratio
    tilt = np.radians(10.0)

    def tilted(x):
        axis = rng.uniform(-math.pi, math.pi, len(x))
        R = rot_y(axis) @ rot_x(rng.uniform(0, tilt, len(x))) @ rot_y(-axis)
        return OrientedBoxes(x.center, x.size, np.asarray(R, dtype=np.float64) @ x.rotation)

    ta, tb = tilted(oa), tilted(ob)
    t_tilted, _ = best_of(lambda: iou3d_oriented(ta, tb), 1)
    return {
        "pairs": n * n, "overlapping_pairs": float((ref > 0).mean()), "iou3d_seconds": round(t_gravity, 4),
        "oriented_seconds": round(t_oriented, 4), "oriented_over_iou3d": round(t_oriented / t_gravity, 1),
        "oriented_tilted_10deg_seconds": round(t_tilted, 4),
        "max_abs_diff_vs_iou3d": float(np.abs(got - ref).max()),
    }


class Det:
    def __init__(self, names, scores, boxes2d, points, boxes3d, pitch, roll):
        self.class_names, self.scores, self.boxes2d, self.points = names, scores, boxes2d, points
        self.boxes3d, self.pitch, self.roll = boxes3d, pitch, roll


def twenty_detections(rec, rng):
    """10 perturbed copies of the GT (10 objects) + 10 random false positives: 20 per image."""
    d = dets_from_gt(rec, rng, noise=0.1)
    fp = dets_from_gt(random_scene(rng, rec.image_id, 10), rng)

    def cat(a, b):
        return np.concatenate([a, b])

    return Det(d.class_names + fp.class_names, cat(d.scores, fp.scores * 0.8), cat(d.boxes2d, fp.boxes2d),
               cat(d.points, fp.points), cat(d.boxes3d, fp.boxes3d), d.pitch, d.roll)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--smoke", action="store_true",
                   help="100 boxes and 20 images instead of 1000 and 500 (does it run?)")
    args = p.parse_args()
    boxes, images = (100, 20) if args.smoke else (1000, 500)
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    out: dict = {"repeat_best_of": args.repeat}
    for name, spread in (("scene_like", 5.0), ("dense", 0.3)):
        a, b = random_boxes(rng, boxes, spread), random_boxes(rng, boxes, spread)
        iou3d(a[:10], b[:10])  # warm-up (torch, imports)
        t_ours, ours = best_of(lambda: iou3d(a, b), args.repeat)
        t_ref, ref = best_of(lambda: shapely_iou3d(a, b), 1)
        out[f"iou3d_{boxes}x{boxes}_{name}"] = {
            "seconds": round(t_ours, 4), "shapely_seconds": round(t_ref, 4),
            "speedup_vs_shapely": round(t_ref / t_ours, 2),
            "overlapping_pairs": float((ref > 0).mean()), "max_abs_diff_vs_shapely": float(np.abs(ours - ref).max()),
        }
        out[f"iou3d_oriented_{name}"] = oriented_timing(a, b, ORIENTED_SIDE[name], args.repeat)
    gt = [random_scene(rng, i, 10) for i in range(images)]
    dets = {rec.image_id: twenty_detections(rec, rng) for rec in gt}
    evaluate(gt[:5], {i: dets[i] for i in range(5)})  # warm-up
    t_eval, report = best_of(lambda: evaluate(gt, dets), args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_predictions(Path(tmp) / "pred.json", list(dets), list(dets.values()))
        t_read, preds = best_of(lambda: read_predictions(path, gt), args.repeat)
        t_eval_read, _ = best_of(lambda: evaluate(gt, preds), args.repeat)
    out[f"full_evaluation_{images}_images_20_dets"] = {
        "seconds_from_detections": round(t_eval, 4), "seconds_read_results_json": round(t_read, 4),
        "seconds_from_parsed_json": round(t_eval_read, 4), "detections": report["counts"]["predictions"],
        "gt_objects": report["counts"]["gt_objects"], "mAP@0.15": report["main"]["mAP_all"],
        "omni3d_AP3D": report["omni3d"]["summary"]["AP3D"],
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

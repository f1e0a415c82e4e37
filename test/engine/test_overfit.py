"""The whole pipeline can fit: a tiny model trained briefly on two SynthRooms images reproduces them.

Data → SceneDataset → Trainer (AdamW, warm-up, decays, consistency losses for the last 10 %)
→ model.safetensors → Predictor on the training images at their own 256 x 192 size (the
network works at 171 x 128, so this also checks the input-pixel mapping) → matched to the
ground truth. Perspective points are checked on objects inside the frame: for a truncated
object the corners can lie outside the extended RoI of its visible box, where the sigmoid
templates cannot reach (a limit of the method, not of the training).
"""
import numpy as np
import pytest
import torch

from perspectivenet_core.data.omni3d_json import read_dataset
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.config import TrainConfig
from perspectivenet_core.evaluation import iou2d
from perspectivenet_core.predictor import Predictor

from engine_helpers import synth_set

ITERS = 220
MIN_VISIBILITY, MIN_SIDE_PX, MAX_TRUNCATION_PP = 0.5, 8.0, 0.05

# What the fit must reach, chosen from how far it spread over 6 runs of this test (training seeds
# 0, 1, 2 on AVX2 kernels at one thread; seed 0 at two threads; seed 0 under ATEN_CPU_CAPABILITY=default;
# seed 0 with NumPy's dispatched kernels off). Two hundred steps amplify rounding differences into
# different end points, so one object can end far from the rest (a stool at IoU 0.667 on one
# machine, 0.98 on another): the criteria are medians with a margin, plus a floor every object must clear.
#: Final loss over first: measured 0.024-0.034 (6x margin).
MAX_LOSS_RATIO = 0.2
#: Median 2D IoU of the matched objects: measured 0.959-0.976 (an unfit model is near 0.5 or unmatched).
MIN_MEDIAN_IOU = 0.9
#: Every object's 2D IoU: measured worst 0.667 (one run), 0.759 (one run), else >= 0.919.
MIN_IOU = 0.5
#: Largest 3D centre error, metres: measured at most 0.061 (5x margin).
MAX_CENTRE_M = 0.3
#: Median / worst perspective-point error (px) of objects inside the frame: measured medians 1.1-3.5,
#: worst 7.0.
MAX_MEDIAN_PP_PX, MAX_PP_PX = 6.0, 12.0


def _match(dets, objects):
    """Greedy one-to-one matching of ground truth (largest first) to same-class detections by 2D IoU."""
    used, out = set(), []
    for o in sorted(objects, key=lambda o: -np.prod(o.box2d[2:] - o.box2d[:2])):
        cands = [i for i, n in enumerate(dets.class_names) if n == o.category and i not in used]
        if not cands:
            out.append((o, None, 0.0))
            continue
        ious = iou2d(dets.boxes2d[cands], o.box2d[None])[:, 0]
        j = cands[int(ious.argmax())]
        used.add(j)
        out.append((o, j, float(ious.max())))
    return out


@pytest.mark.numerics
@pytest.mark.slow
def test_overfits_two_synthrooms_images(tmp_path):
    torch.set_num_threads(2)  # the suite's longest test, run alone: both cores (the fixture restores one)
    data = synth_set(tmp_path / "data", seeds=(0, 1), size=(256, 192), num_objects=(2, 4))
    cfg = TrainConfig.from_dict(dict(
        optimizer="adamw", lr=2e-3, max_iters=ITERS, lr_steps=[int(0.8 * ITERS), int(0.9 * ITERS)], warmup_iters=20,
        batch_size=2, flip_prob=0.0, box_jitter=0.0, checkpoint_every=10**6, model={"loss": {"pp": 10.0}},
    ), base=TrainConfig.tiny())
    result = build_trainer(cfg, data, tmp_path / "run", device=torch.device("cpu"), progress=False).train()
    assert result.losses[-1]["loss"] < MAX_LOSS_RATIO * result.losses[0]["loss"]

    predictor = Predictor.from_checkpoint(tmp_path / "run" / "model.safetensors", score_threshold=0.3)
    rows = []
    for rec in read_dataset(data):
        dets = predictor.predict(rec.load_image(data.parent), rec.K, rec.pitch, rec.roll)
        objects = [o for o in rec.objects if not o.ignore and o.visibility >= MIN_VISIBILITY
                   and min(o.box2d[2:] - o.box2d[:2]) >= MIN_SIDE_PX]
        for o, j, iou in _match(dets, objects):
            pp = np.linalg.norm(dets.points[j] - o.points, axis=1).mean() if j is not None else np.inf
            centre = np.linalg.norm(dets.boxes3d[j, :3] - o.box3d[:3]) if j is not None else np.inf
            rows.append((rec.image_id, o.category, o.truncation, iou, pp, centre))
    figures = "\n".join(f"image {i} {c:12s} trunc {t:.2f}  IoU {iou:.3f}  PP {pp:5.2f} px  centre {d:.3f} m"
                        for i, c, t, iou, pp, d in rows)
    print(f"\nafter {ITERS} steps, loss {result.losses[0]['loss']:.2f} -> {result.losses[-1]['loss']:.3f}\n{figures}")
    assert len(rows) >= 3, "too few annotated objects to show anything:\n" + figures
    ious = [iou for *_, iou, _, _ in rows]
    assert np.median(ious) >= MIN_MEDIAN_IOU and min(ious) >= MIN_IOU, figures
    assert all(d < MAX_CENTRE_M for *_, d in rows), figures
    in_frame = [pp for _, _, t, _, pp, _ in rows if t <= MAX_TRUNCATION_PP]
    assert in_frame and np.median(in_frame) < MAX_MEDIAN_PP_PX and max(in_frame) < MAX_PP_PX, figures

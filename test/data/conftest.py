"""Image records built directly from geometry (no generator): random boxes in front of a camera."""
from __future__ import annotations

import numpy as np
import pytest

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.data.records import ImageRecord, ObjectRecord
from perspectivenet_core.geometry import perspective_points


def build_record(seed: int, n_objects: int = 3, width: int = 64, height: int = 48, *,
                 maps: bool = False, first_object_id: int | None = None) -> ImageRecord:
    """A record with random pixels and ``n_objects`` boxes 3–6 m in front of the camera."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(50, 70)
    K = np.array([[f, 0.0, (width - 1) / 2 + rng.uniform(-2, 2)],
                  [0.0, f * rng.uniform(0.98, 1.02), (height - 1) / 2 + rng.uniform(-2, 2)],
                  [0.0, 0.0, 1.0]])
    pitch, roll = float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.15, 0.15))
    objects = []
    base = seed * 100 if first_object_id is None else first_object_id
    for i in range(n_objects):
        while True:  # keep the projected centre well inside the image
            box = np.concatenate([
                [rng.uniform(-1, 1), rng.uniform(-0.5, 0.8), rng.uniform(3, 6)],
                rng.uniform(0.3, 1.2, 3), [rng.uniform(-np.pi, np.pi)],
            ])
            pts = perspective_points(box, K, pitch, roll)
            if 4 <= pts[0, 0] <= width - 5 and 4 <= pts[0, 1] <= height - 5:
                break
        lo = np.clip(pts.min(0), -0.5, [width - 0.5, height - 0.5])
        hi = np.clip(pts.max(0), -0.5, [width - 0.5, height - 0.5])
        objects.append(ObjectRecord(
            category=CLASSES[int(rng.integers(len(CLASSES)))], box2d=np.concatenate([lo, hi]),
            box3d=box, points=pts, visibility=float(rng.uniform(0.2, 1)), truncation=float(rng.uniform(0, 0.5)),
            ignore=bool(rng.random() < 0.2), object_id=base + i,
        ))
    rec = ImageRecord(
        image_id=seed, width=width, height=height, K=K, pitch=pitch, roll=roll, objects=objects,
        image=rng.integers(0, 256, (height, width, 3), dtype=np.uint8), stamp_ns=int(1e9) * seed + 17,
    )
    if maps:
        rec.depth = rng.uniform(0.5, 8, (height, width)).astype(np.float32)
        rec.instance_mask = rng.integers(-1, n_objects, (height, width)).astype(np.int32)
    return rec


@pytest.fixture
def make_record():
    return build_record

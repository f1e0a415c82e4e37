"""Object sizes per category and the category → part-model table."""
from __future__ import annotations

from typing import Callable

import numpy as np

from ...categories import CLASS_TO_ID, CLASSES, typical_extents
from . import beds as B
from . import furniture as F
from . import lamps as L
from . import seating as C
from . import sinks as K
from . import smallobjects as S
from .parts import ObjectModel, PartBuilder

#: Part model of each of the 30 classes (bins share one model, storage furniture another).
BUILDERS: dict[str, Callable[[PartBuilder, float, float, float], None]] = {
    "recycle_bin": F.bin_, "garbage_bin": F.bin_, "toilet": F.toilet, "stool": C.stool,
    "coffee_table": F.table, "endtable": F.table, "table": F.table, "desk": F.desk,
    "dresser": F.storage, "night_stand": F.storage, "drawer": F.storage, "cabinet": F.storage,
    "bookshelf": F.shelf, "shelf": F.shelf, "bed": B.bed, "sofa": C.sofa, "sofa_chair": C.sofa,
    "chair": C.chair, "cpu": S.cpu, "computer": S.computer, "paper": S.paper, "whiteboard": S.whiteboard,
    "picture": S.picture, "painting": S.painting, "keyboard": S.keyboard, "sink": K.sink,
    "monitor": S.monitor, "lamp": L.lamp, "box": S.box, "pillow": S.pillow,
}
assert set(BUILDERS) == set(CLASSES), "every class needs a part model"

#: Size ranges (W, H, D) replacing the SUN RGB-D means where the synthetic model differs:
#: laptops for "computer", single sheets or reams for "paper", thin wall frames.
SIZE_RANGES: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "computer": ((0.30, 0.40), (0.20, 0.26), (0.22, 0.28)),
    "paper": ((0.21, 0.32), (0.003, 0.05), (0.21, 0.32)),
    "picture": ((0.25, 0.7), (0.2, 0.6), (0.02, 0.05)),
    "painting": ((0.5, 1.3), (0.4, 1.0), (0.03, 0.07)),
    "whiteboard": ((1.2, 2.4), (0.9, 1.25), (0.07, 0.14)),
    "monitor": ((0.45, 0.9), (0.38, 0.62), (0.18, 0.28)),
    "bed": ((0.95, 1.9), (0.8, 1.25), (1.95, 2.15)),
}
#: Log-normal spread of sizes: shared by all axes, and per axis.
SCALE_STD, AXIS_STD = 0.10, 0.07


def sample_extents(category: str, rng: np.random.Generator) -> np.ndarray:
    """Target full extents (W, H, D) in metres for one object of ``category``."""
    if category in SIZE_RANGES:
        return np.array([rng.uniform(lo, hi) for lo, hi in SIZE_RANGES[category]])
    if category == "lamp":
        floor = rng.random() < 0.3
        return np.array([rng.uniform(0.3, 0.5), rng.uniform(1.3, 1.75) if floor else rng.uniform(0.4, 0.75),
                         rng.uniform(0.3, 0.5)])
    if category == "sink":
        pedestal = rng.random() < 0.5
        return np.array([rng.uniform(0.45, 0.65), rng.uniform(0.8, 0.9) if pedestal else rng.uniform(0.18, 0.24),
                         rng.uniform(0.4, 0.52)])
    base = typical_extents()[CLASS_TO_ID[category]]
    scale = np.exp(rng.normal(0.0, SCALE_STD)) * np.exp(rng.normal(0.0, AXIS_STD, 3))
    return base * scale


def build_object(category: str, rng: np.random.Generator, extents: np.ndarray | None = None) -> ObjectModel:
    """Sample sizes (unless given) and build the part model of one object of ``category``."""
    if category not in BUILDERS:
        raise KeyError(f"unknown class {category!r}; known classes: {', '.join(CLASSES)}")
    W, H, D = sample_extents(category, rng) if extents is None else extents
    builder = PartBuilder(category, rng)
    BUILDERS[category](builder, float(W), float(H), float(D))
    return builder.finish()

"""The 30 object classes of the CooP / PerspectiveNet SUN RGB-D benchmark.

A *class id* outside the model is the 0-based index into :data:`CLASSES`; inside the
model (torchvision convention) label 0 is background and class id ``i`` is label
``i + 1``. The typical extents ship with the package (``data/sunrgbd_class_sizes.json``,
with the source of each figure); the model's own size prior is computed from its
training annotations and stored in its checkpoint.
"""
from __future__ import annotations

import colorsys
import json
from functools import lru_cache
from importlib import resources

import numpy as np

_SIZES_FILE = "sunrgbd_class_sizes.json"


@lru_cache(maxsize=1)
def _table() -> dict:
    return json.loads(resources.files("perspectivenet_core.data").joinpath(_SIZES_FILE).read_text())


#: The 30 class names, in the benchmark's order.
CLASSES: tuple[str, ...] = tuple(_table()["classes"])
#: Name → 0-based class id.
CLASS_TO_ID: dict[str, int] = {name: i for i, name in enumerate(CLASSES)}
#: The 10 classes of the paper's Table 1; "bin" merges recycle_bin and garbage_bin.
MAIN_CLASSES: tuple[str, ...] = ("bed", "chair", "sofa", "table", "desk", "toilet", "bin", "sink", "shelf", "lamp")
#: Classes merged into one entry of the paper's table.
MERGED_CLASSES: dict[str, tuple[str, ...]] = {"bin": ("recycle_bin", "garbage_bin")}


#: Order of symmetry about the vertical of each class's shape (geometry.symmetry): 2 = the same
#: after a half turn (rectangular tables, boxes, pillows), 4 = after a quarter turn (square or
#: round footprints: lamps, stools, bins). Every other class has a front (1). SynthRooms draws
#: these objects' yaw over the full circle, so their labelled yaw is arbitrary modulo the turn.
SYMMETRY_TURNS: dict[str, int] = {
    "table": 2, "coffee_table": 2, "endtable": 2, "box": 2, "pillow": 2,
    "lamp": 4, "stool": 4, "recycle_bin": 4, "garbage_bin": 4,
}


def symmetry_turns() -> np.ndarray:
    """Order of symmetry (1, 2 or 4) per class id, in :data:`CLASSES` order: np.ndarray[30] int64."""
    return np.array([SYMMETRY_TURNS.get(name, 1) for name in CLASSES], dtype=np.int64)


def class_turns(name: str) -> int:
    """Order of symmetry of a class name, merged names (``bin``) included (1 if not symmetric)."""
    members = MERGED_CLASSES.get(name, (name,))
    turns = {SYMMETRY_TURNS.get(m, 1) for m in members}
    return min(turns)


def typical_extents() -> np.ndarray:
    """Typical full extents ``(dx, dy, dz)`` in metres per class id.

    Returns:
        np.ndarray[30, 3] float64, in :data:`CLASSES` order.
    """
    extents = _table()["extents_m"]
    return np.array([extents[name] for name in CLASSES], dtype=np.float64)


def class_id(name: str) -> int:
    """0-based class id of ``name``; ``KeyError`` naming the unknown class otherwise."""
    try:
        return CLASS_TO_ID[name]
    except KeyError:
        raise KeyError(f"unknown class {name!r}; known classes: {', '.join(CLASSES)}") from None


def class_color(class_index: int, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """A stable, well-spread RGBA colour (0-1) for a class index (golden-ratio hues)."""
    r, g, b = colorsys.hsv_to_rgb((class_index * 0.618033988749895) % 1.0, 0.85, 0.95)
    return (r, g, b, alpha)

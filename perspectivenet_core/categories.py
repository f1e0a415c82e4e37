"""The 30 object classes of the CooP / PerspectiveNet SUN RGB-D benchmark.

A *class id* outside the model is the 0-based index into :data:`CLASSES`; inside the
model (torchvision convention) label 0 is background and class id ``i`` is label
``i + 1``. The typical extents ship with the package (``data/sunrgbd_class_sizes.json``,
copied from the project's shared data with their sources); the model's own size prior
is computed from its training annotations and stored in its checkpoint.
"""
from __future__ import annotations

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

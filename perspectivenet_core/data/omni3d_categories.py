"""Category names of Omni3D (and other SUN RGB-D conversions) → our 30 classes.

Omni3D's SUN RGB-D split (``cubercnn/data/builtin.py``, ``SUNRGBD_*``) has 38
categories; 18 of them have a counterpart in the CooP / PerspectiveNet list
(:data:`perspectivenet_core.categories.CLASSES`). Every one of our own names maps
to itself, so files written by :mod:`.omni3d_json` read back unchanged.

Choices worth knowing (Omni3D merges some SUN RGB-D labels that our list keeps apart):

- ``bin`` (Omni3D merged trash/recycle bins) → ``garbage_bin``: the paper's table
  merges ``recycle_bin`` and ``garbage_bin`` into "bin" anyway
  (:data:`~perspectivenet_core.categories.MERGED_CLASSES`).
- ``television`` → ``monitor`` (the 30-class list has no TV; screens are monitors).
- ``laptop`` → ``computer``.
- Omni3D categories without a counterpart (``books``, ``bottle``, ``counter``,
  ``cup``, ``door``, ``window``, ``stationery``, …) are *unknown*: the reader skips
  them and names them in one summary warning.

Our classes absent from Omni3D (``dresser``, ``whiteboard``, ``stool``, ``keyboard``,
``drawer``, ``painting``, ``coffee_table``, ``endtable``, ``sofa_chair``,
``recycle_bin``, ``cpu``, ``paper``) only come from other SUN RGB-D conversions
(CooP's), whose spellings are listed below too.
"""
from __future__ import annotations

from ..categories import CLASSES

#: Foreign category name (lower case, single spaces) → one of CLASSES.
CATEGORY_ALIASES: dict[str, str] = {
    # Omni3D SUN RGB-D names
    "bookcase": "bookshelf",
    "night stand": "night_stand",
    "bin": "garbage_bin",
    "shelves": "shelf",
    "television": "monitor",
    "laptop": "computer",
    # other spellings seen in SUN RGB-D conversions
    "nightstand": "night_stand",
    "bookshelves": "bookshelf",
    "book shelf": "bookshelf",
    "trash can": "garbage_bin",
    "garbage bin": "garbage_bin",
    "recycle bin": "recycle_bin",
    "tv": "monitor",
    "drawers": "drawer",
    "sofa chair": "sofa_chair",
    "coffee table": "coffee_table",
    "end table": "endtable",
    "shelf": "shelf",
}


def map_category(name: str) -> str | None:
    """Our class name for a foreign category name, or ``None`` if it has no counterpart.

    Matching ignores case, surrounding spaces and ``_`` vs space.

    >>> map_category("Night Stand"), map_category("bookcase"), map_category("door")
    ('night_stand', 'bookshelf', None)
    """
    key = " ".join(str(name).strip().lower().replace("_", " ").split())
    underscored = key.replace(" ", "_")
    if underscored in CLASSES:
        return underscored
    return CATEGORY_ALIASES.get(key)

"""Room fixtures that are rendered but never annotated: doors, windows, the ceiling light.

They occlude and are occluded like any object (so visibility stays exact), but
their pixels belong to the background (−1) in the instance mask.
"""
from __future__ import annotations

import numpy as np

from .palettes import GLOW, METAL, PLAIN, WINDOW, WOOD
from .parts import ObjectModel, PartBuilder

#: Fixtures per scene (inclusive range).
NUM_FIXTURES = (0, 3)


def door(rng: np.random.Generator) -> ObjectModel:
    """A door leaf in a frame, with a handle; its back against the wall."""
    b = PartBuilder("door", rng)
    W, H, D = rng.uniform(0.8, 1.0), rng.uniform(2.0, 2.15), 0.06
    frame = b.slot("frame", WOOD, "wood")
    leaf = b.slot("leaf", WOOD, "wood") if rng.random() < 0.5 else frame
    handle = b.slot("handle", METAL, "metal")
    f = 0.06
    b.box(-W / 2, -W / 2 + f, 0.0, H, -D / 2, D / 2, frame)
    b.box(W / 2 - f, W / 2, 0.0, H, -D / 2, D / 2, frame)
    b.box(-W / 2, W / 2, H - f, H, -D / 2, D / 2, frame)
    b.box(-W / 2 + f, W / 2 - f, 0.0, H - f, -D / 2 + 0.02, D / 2, leaf)
    b.box(W / 2 - f - 0.12, W / 2 - f - 0.04, 1.0, 1.03, -D / 2 - 0.04, -D / 2 + 0.02, handle)
    return b.finish()


def window(rng: np.random.Generator) -> ObjectModel:
    """A bright glazed window with a frame, a mullion and a sill."""
    b = PartBuilder("window", rng)
    W, H, D = rng.uniform(0.8, 1.8), rng.uniform(0.9, 1.4), 0.08
    frame = b.slot("frame", PLAIN, "frame")
    glass = b.slot("glass", WINDOW, "paper")
    f = 0.05
    b.box(-W / 2, W / 2, 0.0, H, D / 2 - 0.01, D / 2, glass)
    for x0, x1 in ((-W / 2, -W / 2 + f), (W / 2 - f, W / 2), (-f / 2, f / 2)):
        b.box(x0, x1, 0.0, H, D / 2 - 0.04, D / 2 - 0.01, frame)
    b.box(-W / 2, W / 2, H - f, H, D / 2 - 0.04, D / 2 - 0.01, frame)
    b.box(-W / 2 - 0.05, W / 2 + 0.05, -0.03, f, -D / 2, D / 2 - 0.01, frame)
    return b.finish()


def ceiling_light(rng: np.random.Generator) -> ObjectModel:
    """A flat ceiling fixture: a mounting plate and a glowing diffuser (its top at the ceiling)."""
    b = PartBuilder("ceiling_light", rng)
    W = rng.uniform(0.25, 0.5)
    plate = b.slot("plate", PLAIN, "ceramic")
    glow = b.slot("glow", GLOW, "lampshade")
    b.box(-W / 2, W / 2, 0.05, 0.07, -W / 2, W / 2, plate)
    b.box(-W * 0.45, W * 0.45, 0.0, 0.05, -W * 0.45, W * 0.45, glow)
    return b.finish()

"""SynthRooms furniture models: they fill the requested box, draw varied designs of shaped parts, stay cheap."""
from __future__ import annotations

import numpy as np
import pytest

from perspectivenet_core.data.synth.models import build_object, sample_extents
from perspectivenet_core.data.synth.parts import BOX, CONE, CYLINDER, CYLINDER_X, CYLINDER_Z, ROUNDED

FURNITURE = ("bed", "sofa", "sofa_chair", "toilet", "cabinet", "night_stand", "dresser", "drawer", "chair",
             "stool", "table", "coffee_table", "endtable")
#: A bed's headboard rises 0.3 m over its mattress (at most 0.68 m high), above the requested height if need be.
BED_MIN_HEADBOARD = 0.98
#: Drawer pulls (flat strips) stand 8 mm less far off the front than bars and knobs, which reach −D/2.
PULL_SHORTFALL = 0.008
#: Most parts per object (ray casting cost grows with the parts of a scene).
MAX_PARTS = 40
#: Curved shapes each class must use among its builds.
CURVED = {"bed": {ROUNDED, CYLINDER_X}, "sofa": {ROUNDED, CYLINDER_Z}, "toilet": {CONE, ROUNDED, CYLINDER},
          "chair": {CYLINDER, CYLINDER_Z, ROUNDED, CONE}, "cabinet": {CYLINDER, CYLINDER_Z, ROUNDED},
          "dresser": {CYLINDER_X, CYLINDER_Z}, "table": {CYLINDER, CONE}}
BUILDS = 80


def _builds(category: str, seed: int = 7):
    rng = np.random.Generator(np.random.PCG64(seed))
    for _ in range(BUILDS):
        extents = sample_extents(category, rng)
        yield extents, build_object(category, rng, extents)


@pytest.mark.parametrize("category", FURNITURE)
def test_furniture_fills_the_requested_box_with_few_parts(category):
    for (W, H, D), m in _builds(category):
        assert len(m.parts) <= MAX_PARTS, f"{category}: {len(m.parts)} parts"
        dx, dy, dz = m.extents
        assert dx == pytest.approx(W, abs=1e-9)
        if category == "bed":  # the headboard's top is H, or higher over a thick mattress
            assert H - 1e-9 <= dy <= max(H, BED_MIN_HEADBOARD) + 1e-9
        else:
            assert dy == pytest.approx(H, abs=1e-9)
        tol = PULL_SHORTFALL + 1e-9 if category in ("night_stand", "dresser", "drawer") else 1e-9
        assert D - tol <= dz <= D + 1e-9, f"{category}: depth {dz:.4f} for {D:.4f}"


@pytest.mark.parametrize("category", sorted(CURVED))
def test_furniture_uses_curved_parts_and_varies(category):
    shapes, designs = set(), set()
    for _, m in _builds(category, seed=11):
        shapes |= set(m.shapes.tolist())
        designs.add(tuple(m.shapes.tolist()))  # the sequence of part shapes tells designs apart
    assert CURVED[category] <= shapes, f"{category} never uses {CURVED[category] - shapes}"
    assert BOX in shapes
    assert len(designs) >= 4, f"{category}: only {len(designs)} designs"


@pytest.mark.parametrize("category", FURNITURE)
def test_support_surfaces_are_clear_above(category):
    """Nothing of an object rises above its support surface there (what rests on it must not cut its parts)."""
    for _, m in _builds(category, seed=13):
        for x0, x1, z0, z1, y in m.supports:
            lo, hi = m.parts[:, :3] - m.parts[:, 3:] / 2, m.parts[:, :3] + m.parts[:, 3:] / 2
            over = (lo[:, 0] < x1 - 1e-9) & (hi[:, 0] > x0 + 1e-9) & (lo[:, 2] < z1 - 1e-9) & (hi[:, 2] > z0 + 1e-9)
            assert (lo[over, 1] >= y - 1e-9).all(), f"{category}: a part rises above its support (y {y:.3f})"

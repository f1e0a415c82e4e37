"""SynthRooms small objects: hulls are the requested extents, curved parts, variants, screen content."""
from __future__ import annotations

import numpy as np
import pytest

from perspectivenet_core.data.synth import palettes as P
from perspectivenet_core.data.synth.models import build_object, sample_extents
from perspectivenet_core.data.synth.parts import CONE, CYLINDER, CYLINDER_X, CYLINDER_Z, ROUNDED
from perspectivenet_core.data.synth.textures import photo, screen

SMALL = ("lamp", "monitor", "computer", "sink", "keyboard", "box", "pillow", "picture", "painting", "whiteboard",
         "cpu", "paper")
#: Most parts a small object may have (render time scales with parts).
MAX_PARTS = 25


@pytest.mark.parametrize("category", SMALL)
def test_parts_fill_exactly_the_requested_extents(category):
    rng = np.random.Generator(np.random.PCG64(7))
    for _ in range(40):
        extents = sample_extents(category, rng)
        m = build_object(category, rng, extents)
        np.testing.assert_allclose(m.extents, extents, atol=1e-9, err_msg=f"{category} hull is not its extents")
        assert 2 <= len(m.parts) <= MAX_PARTS, f"{category} has {len(m.parts)} parts"


@pytest.mark.parametrize("category, shapes", [
    ("lamp", {CONE, CYLINDER}), ("sink", {CYLINDER, CYLINDER_Z}), ("monitor", {ROUNDED}),
    ("computer", {ROUNDED, CYLINDER_X}), ("pillow", {ROUNDED}), ("keyboard", {ROUNDED}),
])
def test_curved_parts_are_used(category, shapes):
    rng = np.random.Generator(np.random.PCG64(8))
    used = set()
    for _ in range(30):
        used |= set(build_object(category, rng).shapes.tolist())
    assert shapes <= used, f"{category} uses shapes {sorted(used)}, expected {sorted(shapes)} among them"


def _signature(m) -> tuple:
    return tuple(sorted(zip(m.shapes.tolist(), m.materials.tolist())))


@pytest.mark.parametrize("category, short, tall, variants", [
    ("lamp", (0.3, 0.6, 0.35), (0.4, 1.5, 0.4), 3),  # table lamps and desk lamps; floor lamps and torchieres
    ("sink", (0.55, 0.2, 0.45), (0.55, 0.85, 0.45), 3),  # vessel or sunk counter basins; pedestal or vanity
])
def test_lamps_and_sinks_come_in_variants(category, short, tall, variants):
    rng = np.random.Generator(np.random.PCG64(9))
    for extents in (short, tall):
        sigs = {_signature(build_object(category, rng, np.array(extents))) for _ in range(40)}
        assert len(sigs) >= variants, f"{category} of extents {extents}: only {len(sigs)} distinct designs"
    desk = [build_object("lamp", rng, np.array(short)) for _ in range(40)]
    assert any((m.shapes == CYLINDER_X).any() for m in desk), "no desk lamp (a boom along x) among table lamps"


def _screen_face(phase: float, n: int = 24) -> np.ndarray:
    """The screen texture over the front face (−z) of a 0.5 × 0.3 m screen part, (3, n·n)."""
    s, t = np.meshgrid(np.linspace(-0.24, 0.24, n), np.linspace(-0.14, 0.14, n))
    q = np.stack([s.ravel(), t.ravel(), np.full(n * n, -0.001)]).astype(np.float32)
    size = np.repeat(np.array([[0.5], [0.3], [0.002]], np.float32), n * n, 1)
    base = np.full((3, n * n), 0.08, np.float32)
    return screen(base, q, np.full(n * n, 2), size, np.full(n * n, phase, np.float32))


def test_screens_show_content_on_their_front_face():
    phases = np.linspace(0.0, 100.0, 60, endpoint=False) + 0.37
    faces = [_screen_face(p) for p in phases]
    assert all(f.dtype == np.float32 and f.shape == (3, 24 * 24) and 0 <= f.min() and f.max() <= 1 for f in faces)
    on = [f.mean() > 0.3 and f.std() > 0.05 for f in faces]  # bright, with windows, lines or a picture
    assert np.mean(on) >= 0.75, f"only {np.mean(on):.0%} of the screens show content"
    assert len({round(float(f.mean()), 2) for f in faces}) > 20, "screens all show the same content"
    # Sides and back of the screen part keep their dark base colour.
    n = 16
    q = np.zeros((3, n), np.float32)
    base = np.full((3, n), 0.08, np.float32)
    side = screen(base, q, np.zeros(n, int), np.ones((3, n), np.float32), np.full(n, 3.0, np.float32))
    np.testing.assert_allclose(side, base)


def test_photos_are_varied_pictures():
    n = 20
    s, t = np.meshgrid(np.linspace(-0.2, 0.2, n), np.linspace(-0.15, 0.15, n))
    q = np.stack([s.ravel(), t.ravel(), np.zeros(n * n)]).astype(np.float32)
    size = np.repeat(np.array([[0.45], [0.35], [0.01]], np.float32), n * n, 1)
    base = np.ones((3, n * n), np.float32)
    pics = [photo(base, q, np.full(n * n, 2), size, np.full(n * n, p, np.float32)) for p in np.arange(0.3, 30, 1.1)]
    assert all(p.dtype == np.float32 and 0 <= p.min() and p.max() <= 1 for p in pics)
    assert all(p.std() > 0.04 for p in pics), "a photo is a flat colour"
    assert len({round(float(p.mean()), 2) for p in pics}) > 10
    assert P.PHOTO in {int(m) for m in build_object("picture", np.random.Generator(np.random.PCG64(1))).materials}

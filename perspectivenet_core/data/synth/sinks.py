"""Part models of sinks: a basin on a pedestal or a vanity unit, or a counter basin, with a tap.

Same conventions as furniture.py: extents ``W`` (x), ``H`` (height), ``D`` (z), front
towards −z, back (the wall, the tap) at +z; every sink's parts fill exactly
``[−W/2, W/2] × [0, H] × [−D/2, D/2]``. A basin is a rim (four walls, the back one a
deck carrying the tap) around a bowl whose rounded underside is its outer shell and
whose floor, with a drain, is seen through the opening; a vessel basin on a counter
is a rounded bowl whose inside is drawn as shaded ellipses. The tap (a mixer: a body, a
spout and a lever, or a spout between two cross handles) reaches the top ``H``.
"""
from __future__ import annotations

import math

from .palettes import CERAMIC, METAL, PLAIN, WOOD
from .parts import PartBuilder

#: Share of tall sinks (``H`` > 0.5 m) built as vanity units (a cabinet under the basin).
VANITY = 0.3


def sink(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A pedestal basin or a vanity unit when ``H`` is tall, else a counter basin."""
    r = b.rng
    ceramic = b.slot("ceramic", CERAMIC, "ceramic")
    tap_h = min(r.uniform(0.1, 0.16), H * 0.45)
    rim = H - tap_h  # top of the basin
    if H > 0.5:
        bowl_h = r.uniform(0.15, 0.2)
        if r.random() < VANITY:
            _vanity(b, W, rim - bowl_h, D)
            _basin(b, W, rim - bowl_h, rim, D, ceramic, shell=False)
        else:
            pw = W * r.uniform(0.22, 0.32)
            col = b.slot("pedestal", CERAMIC, "ceramic") if r.random() < 0.2 else ceramic
            z0 = D / 2 - pw * r.uniform(0.9, 1.3)
            if r.random() < 0.5:  # flaring towards the floor
                b.cone(-pw / 2 * 1.3, pw / 2 * 1.3, 0.0, rim - bowl_h * 0.5, z0 - pw * 0.15, D / 2, col,
                       r.uniform(0.55, 0.75))
            else:
                b.cylinder(-pw / 2, pw / 2, 0.0, rim - bowl_h * 0.5, z0, D / 2, col)
            _basin(b, W, rim - bowl_h, rim, D, ceramic, shell=True)
    elif r.random() < 0.6:
        _vessel(b, W, rim, D, ceramic)
    else:
        _basin(b, W, 0.0, rim, D, ceramic, shell=r.random() < 0.5)
    _tap(b, W, rim, H, D)


def _vessel(b: PartBuilder, W: float, h1: float, D: float, slot: str) -> None:
    """A bowl standing on the counter: a rounded body, its inside two shaded ellipses and a drain.

    The back deck (the tap's) spans the full width behind the bowl.
    """
    r = b.rng
    back = r.uniform(0.07, 0.1)
    deck = b.slot("deck", CERAMIC, "ceramic")
    b.box(-W / 2, W / 2, 0.0, 0.02, D / 2 - back, D / 2, deck)
    bd = D - back * 0.6
    bz = -D / 2 + bd / 2
    p = r.uniform(0.35, 0.6)
    b.rounded(-W / 2, W / 2, 0.0, h1 - 0.003, -D / 2, -D / 2 + bd, slot, p)
    k = 0.92 * math.sqrt(1.0 - 1.0 / (math.sqrt(3) - p * (math.sqrt(3) - 1)) ** 2)  # the flat top's radius
    wall = b.slot("wall", PLAIN, "basin_inside")
    bowl = b.slot("bowl", PLAIN, "basin_floor")
    b.cylinder(-W / 2 * k, W / 2 * k, h1 - 0.003, h1 - 0.002, bz - bd / 2 * k, bz + bd / 2 * k, wall)
    b.cylinder(-W / 2 * k * 0.6, W / 2 * k * 0.6, h1 - 0.002, h1 - 0.001, bz - bd / 2 * k * 0.6,
               bz + bd / 2 * k * 0.6, bowl)
    drain = b.slot("drain", PLAIN, "metal")
    b.cylinder(-0.02, 0.02, h1 - 0.001, h1, bz - 0.02, bz + 0.02, drain)


def _basin(b: PartBuilder, W: float, h0: float, h1: float, D: float, slot: str, shell: bool) -> None:
    """Rim walls over ``h1 − lip .. h1`` around an opening; its floor the top of a rounded shell (``shell``).

    Without ``shell`` the basin is sunk in a flat counter: the rim walls go down to ``h0``.
    """
    r = b.rng
    depth = h1 - h0
    inner = depth * r.uniform(0.45, 0.6)  # how far below the rim the floor lies
    lip = inner + depth * 0.1 if shell else depth
    front, side = r.uniform(0.025, 0.045), max(r.uniform(0.025, 0.045), W * r.uniform(0.03, 0.12))
    back = r.uniform(0.07, 0.1)  # the deck carrying the tap
    top = h1 - lip
    b.rounded(-W / 2, W / 2, top, h1, -D / 2, -D / 2 + front, slot, 0.3)
    b.box(-W / 2, W / 2, top, h1, D / 2 - back, D / 2, slot)
    b.box(-W / 2, -W / 2 + side, top, h1, -D / 2 + front, D / 2 - back, slot)
    b.box(W / 2 - side, W / 2, top, h1, -D / 2 + front, D / 2 - back, slot)
    floor_h = h1 - inner
    if shell:  # the bowl: its underside rounded, its top the floor seen through the opening
        b.rounded(-W / 2 + 0.01, W / 2 - 0.01, h0, floor_h, -D / 2 + 0.01, D / 2 - 0.01, slot,
                  r.uniform(0.55, 0.8))
    else:
        b.box(-W / 2 + side, W / 2 - side, floor_h - 0.02, floor_h, -D / 2 + front, D / 2 - back, slot)
    drain = b.slot("drain", PLAIN, "metal")
    dw = 0.04
    dz = (front - back) / 2 * 0.5
    b.cylinder(-dw / 2, dw / 2, floor_h, floor_h + 0.003, dz - dw / 2, dz + dw / 2, drain)


def _vanity(b: PartBuilder, W: float, h1: float, D: float) -> None:
    """A cabinet under a sunk basin: plinth, body, two doors with handles."""
    r = b.rng
    wood = b.slot("vanity", WOOD, "vanity")
    handle = b.slot("handle", METAL, "chrome")
    plinth = r.uniform(0.05, 0.1)
    b.box(-W / 2 + 0.02, W / 2 - 0.02, 0.0, plinth, -D / 2 + 0.04, D / 2, wood)
    gap = 0.004
    b.box(-W / 2, W / 2, plinth, h1, -D / 2 + 0.03, D / 2, wood)
    for x0, x1 in ((-W / 2 + gap, -gap / 2), (gap / 2, W / 2 - gap)):  # doors, handles at the middle
        b.box(x0, x1, plinth + gap, h1 - gap, -D / 2 + 0.012, -D / 2 + 0.03, wood)
        hx = x1 - 0.04 if x0 < 0 else x0 + 0.04
        b.box(hx - 0.006, hx + 0.006, h1 - 0.2, h1 - 0.06, -D / 2, -D / 2 + 0.012, handle)


def _tap(b: PartBuilder, W: float, rim: float, H: float, D: float) -> None:
    """A mixer (body, spout, lever) or a spout between two cross handles, on the back deck."""
    r = b.rng
    metal = b.slot("tap", METAL, "chrome")
    tz = D / 2 - r.uniform(0.035, 0.05)
    tw = r.uniform(0.03, 0.045)
    spout = r.uniform(0.11, 0.16)
    b.cylinder(-tw / 2, tw / 2, rim, H - 0.012, tz - tw / 2, tz + tw / 2, metal)
    sw = tw * 0.6
    b.cylinder(-sw / 2, sw / 2, H - 0.012 - sw * 1.5, H - 0.012 - sw * 0.5, tz - spout, tz, metal, axis="z")
    if r.random() < 0.6:  # a lever on top
        b.box(-0.008, 0.008, H - 0.012, H, tz - 0.005, min(tz + 0.05, D / 2), metal)
    else:  # two cross handles
        b.box(-0.006, 0.006, H - 0.012, H, tz - 0.006, tz + 0.006, metal)
        for sx in (-1, 1):
            cx = sx * min(W * 0.15, 0.07)
            b.cylinder(cx - 0.012, cx + 0.012, rim, rim + 0.03, tz - 0.012, tz + 0.012, metal)
            b.box(cx - 0.025, cx + 0.025, rim + 0.03, rim + 0.04, tz - 0.004, tz + 0.004, metal)

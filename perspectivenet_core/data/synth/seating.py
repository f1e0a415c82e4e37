"""Part models of seating: chairs (dining, office, stacking), stools, sofas and sofa chairs.

Builders take target full extents ``W`` (x), ``H`` (height), ``D`` (z) and fill
``[−W/2, W/2] × [0, H] × [−D/2, D/2]``; the front (the seat's edge) is −z (see parts.py).
Cushions and upholstered parts are rounded boxes, tubes and castors cylinders.
"""
from __future__ import annotations

import math

from .furniture import LEG_KINDS, four_legs, leg
from .palettes import FABRIC, LEATHER, METAL, PLASTIC, WOOD
from .parts import PartBuilder

#: Chair types drawn per chair, with their probabilities.
CHAIR_TYPES = (("dining", 0.45), ("office", 0.33), ("stacking", 0.22))
#: Back designs of a dining chair.
BACKS = ("vertical_slats", "rails", "panel", "upholstered", "spindles")
#: Spokes of an office chair's star base.
STAR_ARMS = 5


def _star_base(b: PartBuilder, W: float, D: float, frame: str, wheel: str) -> None:
    """A five-spoke base on castors reaching x = ±W/2 and z = −D/2: each spoke two steps of box."""
    cw, cd = 0.02, 0.03  # castor half width (x) and half length (z)
    rx = (W / 2 - cw) / math.sin(2 * math.pi / STAR_ARMS)  # spokes 1 and 4 reach the sides
    rz = D / 2 - cd  # spoke 0 reaches the front
    for k in range(STAR_ARMS):
        a = 2 * math.pi * k / STAR_ARMS
        dx, dz = math.sin(a) * rx, -math.cos(a) * rz  # spoke 0 points to the front (−z)
        for f0, f1 in ((0.12, 0.55), (0.5, 0.88)):
            cx, cz = dx * (f0 + f1) / 2, dz * (f0 + f1) / 2
            hx, hz = abs(dx) * (f1 - f0) / 2 + 0.02, abs(dz) * (f1 - f0) / 2 + 0.02
            b.box(cx - hx, cx + hx, 0.05, 0.085, cz - hz, cz + hz, frame)
        b.cylinder(dx - cw, dx + cw, 0.0, 0.05, dz - cd, dz + cd, wheel, axis="z")
    b.cylinder(-0.05, 0.05, 0.04, 0.1, -0.05, 0.05, frame)  # hub


def _office(b: PartBuilder, W: float, H: float, D: float, hs: float) -> None:
    """Office chair: star base on castors, gas lift, cushioned seat and back, optional armrests."""
    r = b.rng
    frame = b.slot("frame", METAL, "dark")
    wheel = b.slot("wheel", PLASTIC, "dark")
    cover = b.slot("cover", FABRIC, "fabric") if r.random() < 0.7 else b.slot("cover", LEATHER, "leather")
    _star_base(b, W, D, frame, wheel)
    b.cylinder(-0.025, 0.025, 0.1, hs - 0.07, -0.025, 0.025, frame)  # gas cylinder
    b.box(-0.09, 0.09, hs - 0.09, hs - 0.06, -0.1, 0.1, frame)  # seat mechanism
    b.rounded(-W * 0.42, W * 0.42, hs - 0.06, hs + 0.02, -D * 0.42, D * 0.3, cover, r.uniform(0.35, 0.6))
    zb = D / 2 - D * 0.1  # the back rest's front; it reaches D/2
    b.box(-0.03, 0.03, hs - 0.08, hs + 0.16, zb + 0.01, min(zb + 0.06, D / 2), frame)  # back post
    mesh = r.random() < 0.35
    back = b.slot("mesh", FABRIC, "dark") if mesh else cover
    hb0 = hs + r.uniform(0.08, 0.14)
    if mesh:  # a frame around a thin mesh
        b.rounded(-W * 0.4, W * 0.4, hb0, H, zb, D / 2, frame, 0.4)
        b.box(-W * 0.36, W * 0.36, hb0 + 0.04, H - 0.04, zb - 0.005, D / 2 - 0.01, back)
    else:
        b.rounded(-W * 0.4, W * 0.4, hb0, H, zb, zb + D * 0.1, back, r.uniform(0.35, 0.6))
    if r.random() < 0.6:  # armrests on uprights
        for s in (-1, 1):
            x = s * (W / 2 - 0.03)
            b.rounded(x - 0.03, x + 0.03, hs + 0.19, hs + 0.23, -D * 0.3, D * 0.12, wheel, 0.5)
            b.box(x - 0.015, x + 0.015, hs - 0.04, hs + 0.19, -D * 0.02, D * 0.04, frame)
    b.support(-W / 2 + 0.07, W / 2 - 0.07, -D * 0.4, D * 0.25, hs + 0.02)  # between the armrests


def _stacking(b: PartBuilder, W: float, H: float, D: float, hs: float) -> None:
    """Stacking chair: tubular metal legs (or a sled frame), a moulded seat and back."""
    r = b.rng
    tube = b.slot("frame", METAL, "metal")
    shell = b.slot("shell", PLASTIC, "plastic") if r.random() < 0.7 else b.slot("shell", WOOD, "wood")
    t = r.uniform(0.02, 0.03)
    zb = D / 2 - 0.04
    sled = r.random() < 0.4
    for sx in (-1, 1):
        x = sx * (W / 2 - t / 2 - 0.01)
        if sled:  # runners on the floor joining the front and back tubes
            b.cylinder(x - t / 2, x + t / 2, 0.0, t, -D / 2 + 0.02, zb + t / 2, tube, axis="z")
            b.cylinder(x - t / 2, x + t / 2, t, hs - 0.03, -D / 2 + 0.02, -D / 2 + 0.02 + t, tube)
        else:
            b.cylinder(x - t / 2, x + t / 2, 0.0, hs - 0.03, -D / 2 + 0.03, -D / 2 + 0.03 + t, tube)
        b.cylinder(x - t / 2, x + t / 2, 0.0, H - 0.05, zb - t / 2, zb + t / 2, tube)  # back leg and post
        b.cylinder(x - t / 2, x + t / 2, hs - 0.05, hs - 0.05 + t, -D / 2 + 0.03, zb, tube, axis="z")
    b.rounded(-W / 2, W / 2, hs - 0.04, hs, -D / 2, zb, shell, 0.35)
    b.rounded(-W / 2 + 0.01, W / 2 - 0.01, hs + (H - hs) * r.uniform(0.35, 0.5), H, zb - 0.01, D / 2, shell,
              r.uniform(0.3, 0.5))
    b.support(-W / 2, W / 2, -D / 2, zb - 0.02, hs)


def _dining(b: PartBuilder, W: float, H: float, D: float, hs: float) -> None:
    """Dining chair: four legs of a drawn design, rear legs rising into the back posts, a back design."""
    r = b.rng
    wood = b.slot("frame", WOOD, "wood") if r.random() < 0.75 else b.slot("frame", METAL, "metal")
    padded = r.random() < 0.45
    seat = b.slot("seat", FABRIC, "fabric") if padded else wood
    st = r.uniform(0.035, 0.06)
    lt = r.uniform(0.03, 0.05)
    bt = r.uniform(0.025, 0.045)
    kind = LEG_KINDS[int(r.integers(len(LEG_KINDS)))]
    for sx in (-1, 1):
        x = sx * (W / 2 - lt / 2 - 0.01)
        leg(b, x, -D / 2 + 0.01 + lt / 2, 0.0, hs - st, lt, wood, kind)
        rear = "round" if kind in ("round", "turned") else "square"
        leg(b, x, D / 2 - bt / 2, 0.0, H, bt, wood, rear)
    if padded:
        b.box(-W / 2 + 0.01, W / 2 - 0.01, hs - st, hs - st * 0.4, -D / 2 + 0.01, D / 2 - bt, wood)  # frame
        b.rounded(-W / 2, W / 2, hs - st * 0.5, hs, -D / 2, D / 2 - bt, seat, 0.4)
    else:
        b.box(-W / 2, W / 2, hs - st, hs, -D / 2, D / 2 - bt, seat)
    if r.random() < 0.4:  # stretchers between the legs
        hr = hs * 0.3
        for sx in (-1, 1):
            x = sx * (W / 2 - lt / 2 - 0.01)
            b.box(x - 0.01, x + 0.01, hr, hr + 0.02, -D / 2 + 0.02, D / 2 - bt, wood)
        b.box(-W / 2 + lt, W / 2 - lt, hr + 0.04, hr + 0.06, -0.01, 0.01, wood)
    x0, x1 = -W / 2 + 0.01 + lt, W / 2 - 0.01 - lt
    z0, z1 = D / 2 - bt * 0.85, D / 2 - bt * 0.15
    design = BACKS[int(r.integers(len(BACKS)))]
    hb0 = hs + (H - hs) * r.uniform(0.1, 0.3)
    if design == "upholstered":
        b.rounded(x0 - lt * 0.5, x1 + lt * 0.5, hb0, H - 0.01, z0 - 0.03, D / 2, seat, 0.4)
    elif design == "panel":
        b.box(x0, x1, hb0, H - 0.02, z0, z1, wood if r.random() < 0.6 else seat)
    else:
        b.box(x0, x1, H - r.uniform(0.06, 0.12), H - 0.01, z0, z1, wood)  # top rail
        if design == "rails":
            for f in (0.35, 0.62):
                h = hs + (H - hs) * f
                b.box(x0, x1, h - 0.03, h + 0.03, z0, z1, wood)
        else:
            n = int(r.integers(3, 6)) if design == "vertical_slats" else int(r.integers(5, 9))
            b.box(x0, x1, hb0 - 0.04, hb0, z0, z1, wood)  # bottom rail
            gap = (x1 - x0) / n
            w = gap * (0.45 if design == "vertical_slats" else 0.25)
            for i in range(n):
                cx = x0 + (i + 0.5) * gap
                if design == "spindles":
                    b.cylinder(cx - w / 2, cx + w / 2, hb0, H - 0.06, z0, z1, wood)
                else:
                    b.box(cx - w / 2, cx + w / 2, hb0, H - 0.06, z0, z1, wood)
    if r.random() < 0.2:  # armrests
        for sx in (-1, 1):
            x = sx * (W / 2 - lt / 2 - 0.01)
            b.box(x - lt / 2, x + lt / 2, hs + 0.2, hs + 0.23, -D / 2 + 0.04, D / 2 - bt, wood)
            b.cylinder(x - 0.012, x + 0.012, hs, hs + 0.2, -D / 2 + 0.06, -D / 2 + 0.085, wood)
    b.support(-W / 2 + lt + 0.02, W / 2 - lt - 0.02, -D / 2, D / 2 - bt - 0.04, hs)  # inside arms and back


def chair(b: PartBuilder, W: float, H: float, D: float) -> None:
    """One seat of a drawn type: dining, office or stacking, see :data:`CHAIR_TYPES`."""
    r = b.rng
    hs = H * r.uniform(0.5, 0.56)
    u, kind = r.random(), CHAIR_TYPES[-1][0]
    for name, p in CHAIR_TYPES:
        if u < p:
            kind = name
            break
        u -= p
    {"dining": _dining, "office": _office, "stacking": _stacking}[kind](b, W, H, D, hs)


def stool(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Round or square seat on three or four legs with a footrest ring."""
    r = b.rng
    wood = b.slot("frame", WOOD, "wood") if r.random() < 0.6 else b.slot("frame", METAL, "metal")
    seat = b.slot("seat", FABRIC, "fabric") if r.random() < 0.4 else wood
    st = r.uniform(0.04, 0.07)
    if r.random() < 0.6:
        b.cylinder(-W / 2, W / 2, H - st, H, -D / 2, D / 2, seat)
    else:
        b.rounded(-W / 2, W / 2, H - st, H, -D / 2, D / 2, seat, 0.3)
    kind = ("round", "square", "tapered")[int(r.integers(3))]
    four_legs(b, W * 0.4, D * 0.4, 0.0, H - st, 0.035, wood, kind)
    h = H * r.uniform(0.25, 0.4)
    b.cylinder(-W * 0.38, W * 0.38, h, h + 0.02, -D * 0.4 + 0.005, -D * 0.4 + 0.025, wood, axis="x")
    b.cylinder(-W * 0.38, W * 0.38, h, h + 0.02, D * 0.4 - 0.025, D * 0.4 - 0.005, wood, axis="x")
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)


def sofa(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Sofa: base, seat and back cushions, arms (square, rolled or slim) on short feet (``sofa_chair``: one seat)."""
    r = b.rng
    leather = r.random() < 0.3
    cover = b.slot("cover", LEATHER, "leather") if leather else b.slot("cover", FABRIC, "fabric")
    cushion = b.slot("cushion", FABRIC, "fabric") if not leather and r.random() < 0.25 else cover
    feet = b.slot("feet", WOOD, "wood") if r.random() < 0.7 else b.slot("feet", METAL, "metal")
    hs = min(0.46, H * 0.52)
    arm = ("square", "rolled", "slim")[int(r.integers(3))]
    aw = min(W * 0.15, r.uniform(0.1, 0.14) if arm == "slim" else r.uniform(0.14, 0.25))
    bt = D * r.uniform(0.13, 0.2)  # back frame
    bc = D * r.uniform(0.12, 0.18)  # back cushions
    foot = r.uniform(0.04, 0.12)
    four_legs(b, W / 2, D / 2, 0.0, foot, 0.05, feet, ("square", "round", "tapered")[int(r.integers(3))], 0.04)
    ct = r.uniform(0.1, 0.16)  # seat cushion thickness
    zs = D / 2 - bt  # front of the back frame
    b.rounded(-W / 2 + aw, W / 2 - aw, foot, hs - ct, -D / 2 + 0.01, zs, cover, 0.15)  # base
    hbk = H - r.uniform(0.0, 0.12) if r.random() < 0.6 else H
    b.rounded(-W / 2, W / 2, foot, hbk, zs, D / 2, cover, 0.25)  # back frame
    n = 1 if b.category == "sofa_chair" else int(r.integers(2, 4))
    cw = (W - 2 * aw) / n
    for i in range(n):
        x0 = -W / 2 + aw + i * cw
        b.rounded(x0 + 0.005, x0 + cw - 0.005, hs - ct, hs, -D / 2, zs - bc * 0.5, cushion, r.uniform(0.25, 0.4))
        if hbk < H or r.random() < 0.6:  # loose back cushions
            b.rounded(x0 + 0.01, x0 + cw - 0.01, hs - 0.02, H, zs - bc, zs, cushion, r.uniform(0.25, 0.45))
    ah = min(H, hs + r.uniform(0.12, 0.24))
    for s in (-1, 1):
        xo, xi = s * W / 2, s * (W / 2 - aw)
        if arm == "rolled":  # a panel under a bolster that overhangs it
            b.rounded(xo - s * aw * 0.1, xi, foot, ah - aw * 0.5, -D / 2 + 0.03, zs, cover, 0.15)
            b.cylinder(xo, xi, ah - aw, ah, -D / 2, zs, cover, axis="z")
        else:
            b.rounded(xo, xi, foot, ah, -D / 2, zs, cover, 0.35 if arm == "square" else 0.2)
    b.support(-W / 2 + aw, W / 2 - aw, -D / 2, zs - bc, hs)

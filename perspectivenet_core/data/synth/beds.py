"""Part model of a bed: a base on legs or a divan, a mattress, a duvet with folds, pillows, a headboard.

Front (the foot end) is −z, the headboard at +z (see parts.py). Soft parts are rounded boxes,
so once the ray caster draws shapes the mattress has soft edges, the pillows bulge and the
duvet's strips read as folds; as boxes they still give the silhouette of a made bed.
"""
from __future__ import annotations

from .furniture import LEG_KINDS, leg
from .palettes import FABRIC, WOOD
from .parts import PartBuilder

#: Headboard designs drawn per bed.
HEADBOARDS = ("panel", "upholstered", "slats", "posts")


def _headboard(b: PartBuilder, W: float, top: float, Hh: float, z0: float, z1: float, frame: str,
               soft: str, kind: str) -> None:
    """A headboard of design ``kind`` across ``[−W/2, W/2]``, reaching ``Hh``, between z0 and z1."""
    r = b.rng
    pw = min(0.08, (z1 - z0) * 1.2)
    if kind == "upholstered":  # padded panel on two short posts
        for s in (-1, 1):
            b.box(s * W / 2, s * (W / 2 - pw), 0.0, top, z0, z1, frame)
        b.rounded(-W / 2, W / 2, top - 0.05, Hh, z0, z1, soft, r.uniform(0.3, 0.5))
        return
    for s in (-1, 1):  # corner posts, round (with a ball finial) or square
        if kind == "posts":
            b.cylinder(s * W / 2, s * (W / 2 - pw), 0.0, Hh - pw, z0, z1, frame)
            b.rounded(s * W / 2, s * (W / 2 - pw), Hh - pw, Hh, z0, z1, frame, 1.0)
        else:
            b.box(s * W / 2, s * (W / 2 - pw), 0.0, Hh, z0, z1, frame)
    x0, x1 = -W / 2 + pw, W / 2 - pw
    if kind == "slats":
        b.box(x0, x1, Hh - 0.08, Hh - 0.01, z0, z1, frame)
        b.box(x0, x1, top, top + 0.06, z0, z1, frame)
        n = int(r.integers(5, 9))
        gap = (x1 - x0) / n
        for i in range(n):
            cx = x0 + (i + 0.5) * gap
            b.box(cx - gap * 0.22, cx + gap * 0.22, top + 0.06, Hh - 0.08, z0 + 0.01, z1 - 0.01, frame)
    else:
        b.box(x0, x1, top - 0.05, Hh - (0.03 if kind == "panel" else pw + 0.03), z0 + 0.005, z1 - 0.005, frame)


def bed(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A made bed filling ``W × H × D`` (H: the headboard's top)."""
    r = b.rng
    upholstered = r.random() < 0.35
    frame = b.slot("frame", FABRIC, "fabric") if upholstered else b.slot("frame", WOOD, "wood")
    sheet = b.slot("sheet", FABRIC, "bedding")
    duvet = b.slot("duvet", FABRIC, "bedding")
    pillow = b.slot("pillow", FABRIC, "bedding") if r.random() < 0.5 else sheet
    ht = r.uniform(0.05, 0.09)
    divan = r.random() < 0.35
    hf = r.uniform(0.04, 0.08) if divan else r.uniform(0.08, 0.2)
    top = r.uniform(0.3, 0.42) if divan else r.uniform(0.26, 0.38)
    mt = r.uniform(0.16, 0.26)
    hm = top + mt
    Hh = max(H, hm + 0.3)
    footboard = r.random() < 0.3
    zb = D / 2 - ht  # the headboard's front face
    zf = -D / 2 + (ht * 0.8 if footboard else 0.0)  # front of the bedding
    o = 0.035  # the duvet hangs over the frame by this much at the sides
    # Base.
    if divan:
        b.box(-W / 2 + o + 0.05, W / 2 - o - 0.05, 0.0, hf, zf + 0.06, zb - 0.06, frame)
        b.rounded(-W / 2 + o, W / 2 - o, hf, top, zf + o, zb, frame, 0.15)
    else:
        kind = LEG_KINDS[int(r.integers(len(LEG_KINDS)))]
        t = r.uniform(0.05, 0.08)
        for sx in (-1, 1):
            for z in (zf + o + t / 2 + 0.02, zb - t / 2 - 0.02):
                leg(b, sx * (W / 2 - o - t / 2 - 0.02), z, 0.0, hf, t, frame, kind)
        b.box(-W / 2 + o, W / 2 - o, hf, top, zf + o, zb, frame)
    # Mattress, duvet (strips of varied height: folds), its drape over the sides and the foot.
    b.rounded(-W / 2 + o + 0.01, W / 2 - o - 0.01, top, hm, zf + o + 0.01, zb, sheet, r.uniform(0.25, 0.45))
    zd = zf + (zb - zf) * r.uniform(0.58, 0.75)  # the duvet's head end
    drop = min(mt + 0.08, hm - hf - 0.02)
    n = int(r.integers(4, 7))
    step = (W - 2 * o) / n
    for i in range(n):
        x0 = -W / 2 + o + i * step
        b.rounded(x0, x0 + step * 1.05 if i < n - 1 else x0 + step, hm - 0.03, hm + r.uniform(0.04, 0.07),
                  zf + 0.01, zd, duvet, r.uniform(0.35, 0.6))
    for s in (-1, 1):
        b.rounded(s * W / 2, s * (W / 2 - o - 0.015), hm - drop, hm + 0.03, zf + 0.02, zd, duvet, 0.5)
    b.rounded(-W / 2 + 0.01, W / 2 - 0.01, hm - drop, hm + 0.03, zf, zf + o + 0.02, duvet, 0.5)
    b.cylinder(-W / 2 + o * 0.5, W / 2 - o * 0.5, hm - 0.02, hm + 0.1, zd - 0.14, zd, sheet if r.random() < 0.5
               else duvet, axis="x")  # the folded-back edge
    # Pillows against the headboard; pillow objects rest on them (the support surface).
    npl = 1 if W < 1.25 else 2
    pd, ph = r.uniform(0.32, 0.42), r.uniform(0.12, 0.18)
    pw = (W - 2 * o - 0.1) / npl
    for i in range(npl):
        x0 = -W / 2 + o + 0.05 + i * pw
        b.rounded(x0 + 0.02, x0 + pw - 0.02, hm - 0.01, hm + ph, zb - pd - 0.02, zb - 0.01, pillow,
                  r.uniform(0.75, 1.0))
    _headboard(b, W, top, Hh, zb, D / 2, frame, frame, HEADBOARDS[int(r.integers(len(HEADBOARDS)))])
    if footboard:  # a low board, between round posts on some beds
        fh = hm + r.uniform(0.02, 0.15)
        if r.random() < 0.5:
            pw = min(0.08, ht * 1.2)
            for sx in (-1, 1):
                b.cylinder(sx * W / 2, sx * (W / 2 - pw), 0.0, min(fh + 0.15, Hh), -D / 2, zf, frame)
            b.box(-W / 2 + pw, W / 2 - pw, hf, fh, -D / 2 + 0.005, zf - 0.005, frame)
        else:
            b.box(-W / 2, W / 2, 0.0, fh, -D / 2, zf, frame)
    b.support(-W / 2 + o, W / 2 - o, zd, zb, hm + ph)

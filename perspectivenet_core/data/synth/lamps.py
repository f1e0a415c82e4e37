"""Part models of lamps: table lamps, floor lamps (some torchieres) and desk lamps with an arm.

Same conventions as furniture.py: extents ``W`` (x), ``H`` (height), ``D`` (z), front
towards −z; every lamp's parts fill exactly ``[−W/2, W/2] × [0, H] × [−D/2, D/2]``.
A lamp is a base (a disc, a cone, a vase or a column), a stem, and a shade (a cone
narrowing upwards or a drum) whose top and bottom openings show its inside; half the lamps are
lit: the inside glows and a bulb shows under the shade.
"""
from __future__ import annotations

from .palettes import CERAMIC, FABRIC, GLOW, METAL, PLAIN, PLASTIC
from .parts import PartBuilder

#: Share of lamps that are switched on (glowing inside and bulb).
LIT = 0.5
#: Share of short lamps (H < 1 m) built as desk lamps with an arm.
DESK_LAMP = 0.3
#: Share of floor lamps built as torchieres (an upturned bowl at the top).
TORCHIERE = 0.25


def lamp(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A table lamp, a desk lamp with an arm, or (``H`` ≥ 1 m) a floor lamp."""
    r = b.rng
    lit = r.random() < LIT
    if H < 1.0 and r.random() < DESK_LAMP:
        _desk_lamp(b, W, H, D, lit)
    elif H >= 1.0 and r.random() < TORCHIERE:
        _torchiere(b, W, H, D, lit)
    else:
        _shade_lamp(b, W, H, D, lit)


def _shade(b: PartBuilder, W: float, D: float, h0: float, h1: float, lit: bool) -> None:
    """A shade filling ``W × D`` over ``h0..h1``: a cone or a drum, its top opening and, lit, a bulb."""
    r = b.rng
    shade = b.slot("shade", FABRIC, "lampshade")
    inside = b.slot("inside", GLOW, "bulb") if lit else b.slot("inside", PLAIN, "shade_inside")
    taper = 1.0 if r.random() < 0.3 else r.uniform(0.55, 0.85)
    if taper < 1.0:
        b.cone(-W / 2, W / 2, h0, h1, -D / 2, D / 2, shade, taper)
    else:
        b.cylinder(-W / 2, W / 2, h0, h1, -D / 2, D / 2, shade)
    k = taper * 0.9  # the openings, just inside the top and the bottom rims
    b.cylinder(-W / 2 * k, W / 2 * k, h1 - 0.004, h1, -D / 2 * k, D / 2 * k, inside)
    b.cylinder(-W / 2 * 0.93, W / 2 * 0.93, h0 - 0.003, h0 + 0.002, -D / 2 * 0.93, D / 2 * 0.93, inside)
    if lit:
        bw = min(W, D) * 0.22
        b.rounded(-bw / 2, bw / 2, h0 - bw * 0.5, h0 + bw, -bw / 2, bw / 2, inside, 1.0)


def _shade_lamp(b: PartBuilder, W: float, H: float, D: float, lit: bool) -> None:
    """Base, stem and shade: a table lamp or, tall, a floor lamp."""
    r = b.rng
    floor = H >= 1.0
    metal = b.slot("metal", METAL, "metal")
    sh = r.uniform(0.25, 0.38) if floor else H * r.uniform(0.32, 0.45)
    shade_bottom = H - sh
    m = min(W, D)
    kind = "disc" if floor else r.choice(["vase", "cone", "column", "disc"])
    if kind == "vase":  # a ceramic body on a small foot
        body = b.slot("body", CERAMIC, "lamp_base")
        bw, bh = m * r.uniform(0.45, 0.65), shade_bottom * r.uniform(0.45, 0.7)
        fw = bw * 0.55
        b.cylinder(-fw / 2, fw / 2, 0.0, 0.02, -fw / 2, fw / 2, body)
        b.rounded(-bw / 2, bw / 2, 0.02, bh, -bw / 2, bw / 2, body, r.uniform(0.75, 1.0))
        top = bh
    elif kind == "cone":  # a cone narrowing upwards
        body = b.slot("body", PLASTIC, "lamp_base") if r.random() < 0.5 else metal
        bw, bh = m * r.uniform(0.4, 0.6), shade_bottom * r.uniform(0.25, 0.5)
        b.cone(-bw / 2, bw / 2, 0.0, bh, -bw / 2, bw / 2, body, r.uniform(0.2, 0.45))
        top = bh
    elif kind == "column":  # a disc and a thick column up to the shade
        bw = m * r.uniform(0.35, 0.55)
        cw = r.uniform(0.05, 0.09)
        b.cylinder(-bw / 2, bw / 2, 0.0, 0.025, -bw / 2, bw / 2, metal)
        b.cylinder(-cw / 2, cw / 2, 0.025, shade_bottom * r.uniform(0.7, 0.9), -cw / 2, cw / 2, metal)
        top = 0.025
    else:  # a flat disc (a heavier, stepped one under floor lamps)
        bw = m * (r.uniform(0.6, 0.85) if floor else r.uniform(0.4, 0.6))
        bh = r.uniform(0.02, 0.04)
        b.cylinder(-bw / 2, bw / 2, 0.0, bh, -bw / 2, bw / 2, metal)
        if floor:
            b.cone(-bw * 0.3, bw * 0.3, bh, bh + 0.04, -bw * 0.3, bw * 0.3, metal, 0.3)
        top = bh
    sw = r.uniform(0.02, 0.035) if floor else r.uniform(0.012, 0.022)
    b.cylinder(-sw / 2, sw / 2, top, H - sh * 0.3, -sw / 2, sw / 2, metal)
    if floor and r.random() < 0.6:  # a joint halfway up
        jw = sw * 1.8
        b.cylinder(-jw / 2, jw / 2, H * 0.5, H * 0.5 + 0.05, -jw / 2, jw / 2, metal)
    _shade(b, W, D, shade_bottom, H, lit)


def _torchiere(b: PartBuilder, W: float, H: float, D: float, lit: bool) -> None:
    """A floor lamp with an upturned bowl at the top, glowing inside when lit."""
    r = b.rng
    metal = b.slot("metal", METAL, "metal")
    bowl = b.slot("bowl", PLASTIC, "lampshade") if r.random() < 0.5 else metal
    inside = b.slot("inside", GLOW, "bulb") if lit else b.slot("inside", PLAIN, "shade_inside")
    bw = min(W, D) * r.uniform(0.55, 0.8)
    b.cylinder(-bw / 2, bw / 2, 0.0, 0.03, -bw / 2, bw / 2, metal)
    sh = r.uniform(0.12, 0.2)
    sw = r.uniform(0.02, 0.03)
    b.cylinder(-sw / 2, sw / 2, 0.03, H - sh * 0.5, -sw / 2, sw / 2, metal)
    taper = r.uniform(2.0, 3.5)  # wide at the top: the bowl fills W × D there
    b.cone(-W / 2, W / 2, H - sh, H, -D / 2, D / 2, bowl, taper)
    b.cylinder(-W * 0.45, W * 0.45, H - 0.004, H, -D * 0.45, D * 0.45, inside)


def _desk_lamp(b: PartBuilder, W: float, H: float, D: float, lit: bool) -> None:
    """A base at the back left, an upright arm, a boom to the front right and a head facing down."""
    r = b.rng
    metal = b.slot("metal", METAL, "metal")
    body = b.slot("body", PLASTIC, "plastic") if r.random() < 0.6 else metal
    m = min(W, D)
    bw = m * r.uniform(0.4, 0.55)
    bx, bz = -W / 2 + bw / 2, D / 2 - bw / 2  # base centre
    b.cylinder(-W / 2, -W / 2 + bw, 0.0, 0.03, D / 2 - bw, D / 2, body)
    aw = r.uniform(0.014, 0.022)
    hh = min(r.uniform(0.09, 0.14), H * 0.3)  # head height
    hw = m * r.uniform(0.35, 0.5)
    hx, hz = W / 2 - hw / 2, -D / 2 + hw / 2  # head centre
    arm_top = H - aw
    b.cylinder(bx - aw / 2, bx + aw / 2, 0.03, arm_top, bz - aw / 2, bz + aw / 2, metal)  # upright
    j = aw * 1.6
    b.box(bx - j / 2, bx + j / 2, arm_top - j / 2, H, bz - j / 2, bz + j / 2, body)  # joint
    b.cylinder(bx, hx, arm_top, H, bz - aw / 2, bz + aw / 2, metal, axis="x")  # boom along x
    b.cylinder(hx - aw / 2, hx + aw / 2, arm_top, H, hz, bz, metal, axis="z")  # and along z
    b.cone(hx - hw / 2, hx + hw / 2, arm_top - hh, H, hz - hw / 2, hz + hw / 2, body, r.uniform(0.3, 0.5))
    if lit:
        glow = b.slot("bulb", GLOW, "bulb")
        g = hw * 0.8
        b.cylinder(hx - g / 2, hx + g / 2, arm_top - hh - 0.004, arm_top - hh, hz - g / 2, hz + g / 2, glow)

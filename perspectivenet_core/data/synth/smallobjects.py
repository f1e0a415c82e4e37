"""Part models of objects that rest on furniture or hang on walls (lamps: lamps.py, sinks: sinks.py).

Same conventions as furniture.py: extents ``W`` (x), ``H`` (height), ``D`` (z),
front towards −z; every object's parts fill exactly ``[−W/2, W/2] × [0, H] × [−D/2, D/2]``.
Wall objects (picture, painting, whiteboard) have their back at +z, against the wall.
"""
from __future__ import annotations

from .palettes import BOARD, CARDBOARD, FABRIC, GLOW, KEYS, METAL, PAINT, PAPER, PHOTO, PLAIN, PLASTIC, SCREEN, WOOD
from .parts import PartBuilder


def monitor(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A panel (bezel, a screen showing content, a housing at the back) on a stand: neck and foot."""
    r = b.rng
    case = b.slot("case", PLASTIC, "dark") if r.random() < 0.75 else b.slot("case", PLASTIC, "laptop")
    screen = b.slot("screen", SCREEN, "dark")
    pd = min(D * 0.2, r.uniform(0.015, 0.035))  # panel depth
    ph = min(W * r.uniform(0.56, 0.68), H * 0.85)  # panel height (16:9 to 16:10 screens)
    p0 = H - ph  # panel bottom
    pz = r.uniform(-0.3, 0.1) * D / 2  # panel front plane
    bz, chin = r.uniform(0.006, 0.02), r.uniform(1.0, 2.5)
    b.box(-W / 2, W / 2, p0, H, pz, pz + pd, case)
    b.box(-W / 2 + bz, W / 2 - bz, p0 + bz * chin, H - bz, pz - 0.002, pz, screen)
    hw, hh = W * r.uniform(0.4, 0.7), ph * r.uniform(0.4, 0.7)  # housing at the back
    hd = min(r.uniform(0.015, 0.04), D / 2 - pz - pd - 0.04)  # leaves room for the neck
    hc = p0 + ph * 0.5
    b.rounded(-hw / 2, hw / 2, hc - hh / 2, hc + hh / 2, pz + pd, pz + pd + hd, case, 0.5)
    back = pz + pd + hd  # the neck rises behind the housing
    stand = r.choice(["plate", "round", "blade"])
    fh = r.uniform(0.01, 0.02)
    nh = p0 + ph * r.uniform(0.3, 0.5)  # neck top, hidden behind the panel
    if stand == "round":
        fw = min(W * 0.45, D * 1.3)
        b.cylinder(-fw / 2, fw / 2, 0.0, fh, -D / 2, D / 2, case)
        nw = r.uniform(0.03, 0.05)
        b.cylinder(-nw / 2, nw / 2, fh, nh, back - nw * 0.3, back + nw * 0.7, case)
    elif stand == "blade":  # a broad flat neck on a thin plate
        fw = W * r.uniform(0.3, 0.4)
        b.box(-fw / 2, fw / 2, 0.0, fh * 0.6, -D / 2, D / 2, case)
        nw = W * r.uniform(0.2, 0.3)
        b.box(-nw / 2, nw / 2, fh * 0.6, nh, back, back + 0.012, case)
    else:
        fw = min(W * r.uniform(0.35, 0.45), 0.32)
        b.rounded(-fw / 2, fw / 2, 0.0, fh, -D / 2, D / 2, case, 0.3)
        nw = r.uniform(0.04, 0.08)
        b.box(-nw / 2, nw / 2, fh, nh, back, back + r.uniform(0.015, 0.03), case)
    if r.random() < 0.5:  # a power light in the chin
        led = b.slot("led", GLOW, "led")
        b.box(W * 0.4, W * 0.4 + 0.006, p0 + bz * chin * 0.4, p0 + bz * chin * 0.4 + 0.004, pz - 0.001, pz, led)


def keyboard(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A base plate with a raised key field, sometimes a separate number pad, feet at the back."""
    r = b.rng
    case = b.slot("case", PLASTIC, "dark") if r.random() < 0.7 else b.slot("case", PLASTIC, "laptop")
    keys = b.slot("keys", KEYS, "dark")
    th = H * 0.5
    b.rounded(-W / 2, W / 2, H * 0.1, th, -D / 2, D / 2, case, 0.25)
    b.box(-W / 2 + 0.02, -W / 2 + 0.04, 0.0, H * 0.1, D / 2 - 0.03, D / 2 - 0.01, case)  # feet
    b.box(W / 2 - 0.04, W / 2 - 0.02, 0.0, H * 0.1, D / 2 - 0.03, D / 2 - 0.01, case)
    m = 0.012
    if W > 0.38 and r.random() < 0.6:  # main block and number pad
        split = W / 2 - W * 0.22
        b.box(-W / 2 + m, split - 0.015, th, H, -D / 2 + m, D / 2 - m, keys)
        b.box(split + 0.005, W / 2 - m, th, H, -D / 2 + m, D / 2 - m, keys)
    else:
        b.box(-W / 2 + m, W / 2 - m, th, H, -D / 2 + m, D / 2 - m, keys)


def computer(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Open laptop: a deck (keyboard, touchpad) and an upright lid at the back showing its screen."""
    r = b.rng
    case = b.slot("case", PLASTIC, "laptop")
    keys = b.slot("keys", KEYS, "dark")
    pad = b.slot("pad", PLASTIC, "laptop")
    screen = b.slot("screen", SCREEN, "dark")
    bt, lt = r.uniform(0.012, 0.02), r.uniform(0.006, 0.01)  # deck and lid thickness
    zl = D / 2 - lt  # lid front
    b.rounded(-W / 2, W / 2, 0.0, bt, -D / 2, zl, case, 0.2)
    b.box(-W / 2, W / 2, bt * 0.5, H, zl, D / 2 - 0.001, case)
    logo = b.slot("logo", PLASTIC, "laptop") if r.random() < 0.5 else b.slot("logo", GLOW, "led")
    lw = W * r.uniform(0.08, 0.14)  # a logo on the back of the lid
    lh = bt + (H - bt) * 0.55
    b.cylinder(-lw / 2, lw / 2, lh - lw / 2, lh + lw / 2, D / 2 - 0.001, D / 2, logo, axis="z")
    b.cylinder(-W * 0.42, W * 0.42, 0.0, bt + 0.006, zl - 0.012, zl, case, axis="x")  # hinge
    kd = (D - lt) * r.uniform(0.42, 0.5)
    km = W * r.uniform(0.06, 0.1)
    kz1 = zl - 0.02
    b.box(-W / 2 + km, W / 2 - km, bt, bt + 0.002, kz1 - kd, kz1, keys)
    pw, pz1 = W * r.uniform(0.28, 0.38), kz1 - kd - 0.012
    b.box(-pw / 2, pw / 2, bt, bt + 0.001, -D / 2 + 0.012, pz1, pad)
    bz, chin = r.uniform(0.008, 0.015), r.uniform(1.5, 2.5)
    b.box(-W / 2 + bz, W / 2 - bz, bt + bz * chin, H - bz, zl - 0.002, zl, screen)


def cpu(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Tower case with a front bezel, drive bay, power button and feet."""
    case = b.slot("case", PLASTIC, "dark")
    front = b.slot("front", PLASTIC, "metal")
    b.legs(W / 2, D / 2, 0.0, 0.015, 0.03, case, 0.01)
    b.box(-W / 2, W / 2, 0.015, H, -D / 2 + 0.019, D / 2, case)
    b.box(-W / 2 + 0.005, W / 2 - 0.005, 0.02, H - 0.005, -D / 2 + 0.004, -D / 2 + 0.019, front)
    b.box(-W / 2 + 0.02, W / 2 - 0.02, H * 0.78, H * 0.86, -D / 2, -D / 2 + 0.004, case)
    if b.rng.random() < 0.6:
        led = b.slot("led", GLOW, "led")
        b.cylinder(-0.006, 0.006, H * 0.9, H * 0.9 + 0.012, -D / 2 + 0.003, -D / 2 + 0.004, led)


def paper(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A stack of two to four sheets or reams, slightly offset, the stack filling ``W × D``."""
    r = b.rng
    sheet = b.slot("sheet", PAPER, "paper")
    n = int(r.integers(2, 5))
    m = min(0.02, W * 0.1, D * 0.1)
    t = H / n
    for k in range(n):  # the first sheet spans x, the second z; the others lie anywhere inside
        ox = -m if k == 0 else (m if k == 1 else r.uniform(-m, m))
        oz = -m if k == 0 else (m if k == 1 else r.uniform(-m, m))
        b.box(-W / 2 + m + ox, W / 2 - m + ox, k * t, (k + 1) * t, -D / 2 + m + oz, D / 2 - m + oz, sheet)


def pillow(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A soft cushion with a seam round its middle, a bolster, or a cushion with a button."""
    r = b.rng
    cover = b.slot("cover", FABRIC, "bedding" if r.random() < 0.6 else "fabric")
    kind = r.choice(["seam", "bolster", "button"], p=[0.6, 0.1, 0.3])
    if kind == "bolster":  # a roll along x with its end caps
        b.cylinder(-W / 2 + 0.01, W / 2 - 0.01, 0.0, H, -D / 2, D / 2, cover, axis="x")
        cap = b.slot("cap", FABRIC, "fabric")
        b.cylinder(-W / 2, -W / 2 + 0.01, H * 0.1, H * 0.9, -D / 2 * 0.8, D / 2 * 0.8, cap, axis="x")
        b.cylinder(W / 2 - 0.01, W / 2, H * 0.1, H * 0.9, -D / 2 * 0.8, D / 2 * 0.8, cap, axis="x")
        return
    b.rounded(-W / 2 + 0.01, W / 2 - 0.01, 0.0, H, -D / 2 + 0.01, D / 2 - 0.01, cover, r.uniform(0.55, 0.85))
    b.rounded(-W / 2, W / 2, H * 0.42, H * 0.58, -D / 2, D / 2, cover, 0.6)  # the seam
    if kind == "button":
        bw = min(W, D) * 0.06
        b.cylinder(-bw / 2, bw / 2, H - 0.006, H, -bw / 2, bw / 2, cover)


def _frame(b: PartBuilder, W: float, H: float, D: float, f: float, slot: str) -> None:
    """Four bars of width ``f`` around ``[−W/2, W/2] × [0, H]``, depth ``D`` (back at +D/2)."""
    b.box(-W / 2, W / 2, H - f, H, -D / 2, D / 2, slot)
    b.box(-W / 2, W / 2, 0.0, f, -D / 2, D / 2, slot)
    b.box(-W / 2, -W / 2 + f, f, H - f, -D / 2, D / 2, slot)
    b.box(W / 2 - f, W / 2, f, H - f, -D / 2, D / 2, slot)


def picture(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A framed photo (thin frame, sometimes a white mat) or a frameless canvas print."""
    r = b.rng
    photo = b.slot("photo", PHOTO, "paper")
    if r.random() < 0.2:  # a canvas print: the photo wraps round a deep stretcher
        b.box(-W / 2, W / 2, 0.0, H, -D / 2, D / 2, photo)
        back = b.slot("back", PLAIN, "paper")
        b.box(-W / 2 + 0.02, W / 2 - 0.02, 0.02, H - 0.02, D / 2 - 0.001, D / 2, back)
        return
    frame = b.slot("frame", PLAIN, "frame") if r.random() < 0.6 else b.slot("frame", WOOD, "wood")
    f = r.uniform(0.01, 0.03)
    _frame(b, W, H, D, f, frame)
    m = min(W, H) * r.uniform(0.06, 0.15) if r.random() < 0.6 else 0.0
    if m:
        mat = b.slot("mat", PLAIN, "paper")
        b.box(-W / 2 + f, W / 2 - f, f, H - f, D / 2 - D * 0.6, D / 2, mat)
    b.box(-W / 2 + f + m, W / 2 - f - m, f + m, H - f - m, D / 2 - D * 0.65, D / 2 - D * 0.6 * (m > 0), photo)


def painting(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A broad frame (wood, black or gilt, sometimes with an inner moulding) around a canvas."""
    r = b.rng
    frame = b.slot("frame", PLAIN, "frame") if r.random() < 0.4 else b.slot("frame", WOOD, "wood")
    canvas = b.slot("canvas", PAINT, "paper")
    f = r.uniform(0.03, 0.07)
    _frame(b, W, H, D, f, frame)
    if r.random() < 0.5:  # an inner moulding, a little behind the frame's face
        lip = b.slot("lip", METAL, "metal") if r.random() < 0.5 else frame
        g = f * 0.35
        _frame_in(b, W - 2 * f, H - 2 * f, f, D / 2 - D * 0.7, D / 2, g, lip)
        f += g
    b.box(-W / 2 + f, W / 2 - f, f, H - f, D / 2 - D * 0.5, D / 2, canvas)


def _frame_in(b: PartBuilder, w: float, h: float, h0: float, z0: float, z1: float, g: float, slot: str) -> None:
    """Four bars of width ``g`` inside the ``w × h`` opening whose bottom is at ``h0``."""
    b.box(-w / 2, w / 2, h0 + h - g, h0 + h, z0, z1, slot)
    b.box(-w / 2, w / 2, h0, h0 + g, z0, z1, slot)
    b.box(-w / 2, -w / 2 + g, h0 + g, h0 + h - g, z0, z1, slot)
    b.box(w / 2 - g, w / 2, h0 + g, h0 + h - g, z0, z1, slot)


def whiteboard(b: PartBuilder, W: float, H: float, D: float) -> None:
    """White board in an aluminium frame, a marker tray at the bottom with markers and an eraser."""
    r = b.rng
    frame = b.slot("frame", METAL, "metal")
    board = b.slot("board", BOARD, "ceramic")
    ft = min(0.03, D * 0.3)
    f = r.uniform(0.015, 0.03)
    h0 = 0.05
    zf = D / 2 - ft
    b.box(-W / 2, W / 2, H - f, H, zf, D / 2, frame)
    b.box(-W / 2, W / 2, h0, h0 + f, zf, D / 2, frame)
    b.box(-W / 2, -W / 2 + f, h0 + f, H - f, zf, D / 2, frame)
    b.box(W / 2 - f, W / 2, h0 + f, H - f, zf, D / 2, frame)
    b.box(-W / 2 + f, W / 2 - f, h0 + f, H - f, D / 2 - ft * 0.7, D / 2, board)
    b.box(-W * 0.45, W * 0.45, h0 - 0.02, h0 + 0.01, -D / 2, zf, frame)  # tray
    b.box(-W * 0.45, W * 0.45, 0.0, h0 - 0.02, -D / 2, -D / 2 + 0.01, frame)
    b.box(-W * 0.45, W * 0.45, 0.0, h0 - 0.02, zf - 0.01, zf, frame)
    x = r.uniform(-W * 0.4, W * 0.1)
    for k in range(int(r.integers(1, 4))):  # markers lying in the tray
        ink = b.slot(f"marker{k}", PLASTIC, "marker")
        b.cylinder(x, x + 0.13, h0 + 0.01, h0 + 0.028, -D / 2 + 0.012 + 0.02 * k, -D / 2 + 0.03 + 0.02 * k,
                   ink, axis="x")
        x += 0.15
    if r.random() < 0.6 and x + 0.12 < W * 0.45:
        eraser = b.slot("eraser", PLASTIC, "dark")
        b.box(x, x + 0.12, h0 + 0.01, h0 + 0.05, -D / 2 + 0.01, zf - 0.01, eraser)


def box(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A cardboard box, taped and labelled or with open flaps, or a plastic storage box with a lid."""
    r = b.rng
    kind = r.choice(["taped", "open", "storage"], p=[0.55, 0.25, 0.2])
    if kind == "storage":
        body = b.slot("body", PLASTIC, "plastic")
        lid = b.slot("lid", PLASTIC, "plastic") if r.random() < 0.5 else body
        lh = min(0.04, H * 0.15)
        b.rounded(-W / 2 + 0.01, W / 2 - 0.01, 0.0, H - lh, -D / 2 + 0.01, D / 2 - 0.01, body, 0.15)
        b.rounded(-W / 2, W / 2, H - lh, H, -D / 2, D / 2, lid, 0.2)
        b.box(-W * 0.15, W * 0.15, H - lh - 0.03, H - lh, -D / 2 + 0.002, -D / 2 + 0.01, lid)  # grip
        return
    card = b.slot("card", CARDBOARD, "cardboard")
    if kind == "open":  # flaps standing up on the sides, folded back at front and back
        fh = H * r.uniform(0.2, 0.35)
        b.box(-W / 2 + 0.006, W / 2 - 0.006, 0.0, H - fh, -D / 2, D / 2, card)
        b.box(-W / 2, -W / 2 + 0.006, H - fh - 0.01, H, -D / 2, D / 2, card)
        b.box(W / 2 - 0.006, W / 2, H - fh - 0.01, H, -D / 2, D / 2, card)
        inside = b.slot("inside", PLAIN, "shade_inside")
        b.box(-W / 2 + 0.012, W / 2 - 0.012, H - fh - 0.002, H - fh, -D / 2 + 0.006, D / 2 - 0.006, inside)
        return
    tape = b.slot("tape", PLAIN, "tape")
    b.box(-W / 2, W / 2, 0.0, H - 0.002, -D / 2, D / 2, card)
    tw = r.uniform(0.04, 0.06)
    b.box(-tw / 2, tw / 2, H - 0.002, H, -D / 2, D / 2, tape)
    b.box(-tw / 2, tw / 2, H * 0.7, H - 0.002, -D / 2 - 0.0, -D / 2 + 0.001, tape)
    if r.random() < 0.5:  # a shipping label
        label = b.slot("label", PAPER, "paper")
        lw = min(W, H) * 0.3
        x = r.uniform(-W / 2 + 0.02, W / 2 - 0.02 - lw)
        b.box(x, x + lw, H * 0.2, H * 0.2 + lw * 0.7, -D / 2, -D / 2 + 0.001, label)

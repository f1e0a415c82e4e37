"""Part models of objects that rest on furniture or hang on walls.

Same conventions as furniture.py: extents ``W`` (x), ``H`` (height), ``D`` (z),
front towards −z. Wall objects (picture, painting, whiteboard) have their back
at +z, against the wall.
"""
from __future__ import annotations

from .palettes import BOARD, CARDBOARD, CERAMIC, FABRIC, KEYS, METAL, PAINT, PAPER, PHOTO, PLAIN, PLASTIC, SCREEN
from .parts import PartBuilder


def monitor(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Panel with a screen on a neck and a base plate."""
    r = b.rng
    case = b.slot("case", PLASTIC, "dark")
    screen = b.slot("screen", SCREEN, "dark")
    pd = min(0.05, D * 0.25)
    ph = H * r.uniform(0.6, 0.75)
    bz = 0.015
    b.box(-W / 2, W / 2, H - ph, H, -pd / 2, pd / 2, case)
    b.box(-W / 2 + bz, W / 2 - bz, H - ph + bz * 1.5, H - bz, -pd / 2 - 0.003, -pd / 2, screen)
    b.box(-0.03, 0.03, 0.015, H - ph + 0.05, pd / 2, pd / 2 + 0.025, case)
    bw = min(W * 0.4, 0.3)
    b.box(-bw / 2, bw / 2, 0.0, 0.015, -D / 2, D / 2, case)


def keyboard(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Base plate with a raised key field."""
    case = b.slot("case", PLASTIC, "dark")
    keys = b.slot("keys", KEYS, "dark")
    b.box(-W / 2, W / 2, 0.0, H * 0.55, -D / 2, D / 2, case)
    b.box(-W / 2 + 0.012, W / 2 - 0.012, H * 0.55, H, -D / 2 + 0.012, D / 2 - 0.015, keys)


def lamp(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Base, pole and a shade (table or floor lamp)."""
    r = b.rng
    metal = b.slot("metal", METAL, "metal")
    shade = b.slot("shade", FABRIC, "lampshade")
    sh = min(H * r.uniform(0.25, 0.4), r.uniform(0.22, 0.35))
    bw = W * r.uniform(0.4, 0.6)
    b.box(-bw / 2, bw / 2, 0.0, 0.03, -bw / 2, bw / 2, metal)
    pw = min(0.03, W * 0.08)
    b.box(-pw / 2, pw / 2, 0.03, H - sh * 0.4, -pw / 2, pw / 2, metal)
    b.box(-W / 2, W / 2, H - sh, H, -D / 2, D / 2, shade)
    b.box(-W * 0.4, W * 0.4, H - sh * 0.3, H - sh * 0.0 + 0.01, -D * 0.4, D * 0.4, shade)


def computer(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Open laptop: a base with a keyboard and an upright screen lid at the back."""
    case = b.slot("case", PLASTIC, "metal")
    keys = b.slot("keys", KEYS, "dark")
    screen = b.slot("screen", SCREEN, "dark")
    bt = 0.02
    b.box(-W / 2, W / 2, 0.0, bt, -D / 2, D / 2 - 0.01, case)
    b.box(-W / 2 + 0.02, W / 2 - 0.02, bt, bt + 0.003, -D / 2 + D * 0.35, D / 2 - 0.03, keys)
    b.box(-W / 2, W / 2, 0.0, H, D / 2 - 0.01, D / 2, case)
    b.box(-W / 2 + 0.015, W / 2 - 0.015, bt + 0.015, H - 0.015, D / 2 - 0.013, D / 2 - 0.01, screen)


def cpu(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Tower case with a front bezel, drive bay and feet."""
    case = b.slot("case", PLASTIC, "dark")
    front = b.slot("front", PLASTIC, "metal")
    b.legs(W / 2, D / 2, 0.0, 0.015, 0.03, case, 0.01)
    b.box(-W / 2, W / 2, 0.015, H, -D / 2 + 0.015, D / 2, case)
    b.box(-W / 2 + 0.005, W / 2 - 0.005, 0.02, H - 0.005, -D / 2, -D / 2 + 0.015, front)
    b.box(-W / 2 + 0.02, W / 2 - 0.02, H * 0.78, H * 0.86, -D / 2 - 0.004, -D / 2, case)


def paper(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A stack of two to four sheets or reams, slightly offset."""
    r = b.rng
    sheet = b.slot("sheet", PAPER, "paper")
    n = int(r.integers(2, 5))
    h = 0.0
    for _ in range(n):
        t = H / n
        ox, oz = r.uniform(-0.02, 0.02), r.uniform(-0.02, 0.02)
        b.box(-W / 2 + 0.02 + ox, W / 2 - 0.02 + ox, h, h + t, -D / 2 + 0.02 + oz, D / 2 - 0.02 + oz, sheet)
        h += t


def pillow(b: PartBuilder, W: float, H: float, D: float) -> None:
    """A soft block: a thick core with a wider, thinner seam layer."""
    cover = b.slot("cover", FABRIC, "bedding" if b.rng.random() < 0.6 else "fabric")
    b.box(-W / 2 + 0.04, W / 2 - 0.04, 0.0, H, -D / 2 + 0.04, D / 2 - 0.04, cover)
    b.box(-W / 2, W / 2, H * 0.3, H * 0.7, -D / 2, D / 2, cover)
    b.box(-W / 2 + 0.02, W / 2 - 0.02, H * 0.12, H * 0.88, -D / 2 + 0.02, D / 2 - 0.02, cover)


def _frame(b: PartBuilder, W: float, H: float, D: float, f: float, slot: str) -> None:
    """Four bars of width ``f`` around ``[−W/2, W/2] × [0, H]``, depth ``D`` (back at +D/2)."""
    b.box(-W / 2, W / 2, H - f, H, -D / 2, D / 2, slot)
    b.box(-W / 2, W / 2, 0.0, f, -D / 2, D / 2, slot)
    b.box(-W / 2, -W / 2 + f, f, H - f, -D / 2, D / 2, slot)
    b.box(W / 2 - f, W / 2, f, H - f, -D / 2, D / 2, slot)


def picture(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Thin frame, a white mat and a photo."""
    r = b.rng
    frame = b.slot("frame", PLAIN, "frame")
    mat = b.slot("mat", PAPER, "paper")
    photo = b.slot("photo", PHOTO, "paper")
    f = r.uniform(0.01, 0.03)
    _frame(b, W, H, D, f, frame)
    b.box(-W / 2 + f, W / 2 - f, f, H - f, D / 2 - D * 0.6, D / 2, mat)
    m = min(W, H) * r.uniform(0.0, 0.12)
    b.box(-W / 2 + f + m, W / 2 - f - m, f + m, H - f - m, D / 2 - D * 0.65, D / 2 - D * 0.6, photo)


def painting(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Broad wooden frame around a painted canvas."""
    r = b.rng
    frame = b.slot("frame", PLAIN, "frame") if r.random() < 0.5 else b.slot("frame", FABRIC, "wood")
    canvas = b.slot("canvas", PAINT, "paper")
    f = r.uniform(0.03, 0.07)
    _frame(b, W, H, D, f, frame)
    b.box(-W / 2 + f, W / 2 - f, f, H - f, D / 2 - D * 0.5, D / 2, canvas)


def whiteboard(b: PartBuilder, W: float, H: float, D: float) -> None:
    """White board in an aluminium frame, with a marker tray at the bottom."""
    frame = b.slot("frame", METAL, "metal")
    board = b.slot("board", BOARD, "ceramic")
    ft = min(0.03, D * 0.3)
    f = 0.02
    h0 = 0.05
    _frame_shift = D / 2 - ft
    b.box(-W / 2, W / 2, H - f, H, _frame_shift, D / 2, frame)
    b.box(-W / 2, W / 2, h0, h0 + f, _frame_shift, D / 2, frame)
    b.box(-W / 2, -W / 2 + f, h0 + f, H - f, _frame_shift, D / 2, frame)
    b.box(W / 2 - f, W / 2, h0 + f, H - f, _frame_shift, D / 2, frame)
    b.box(-W / 2 + f, W / 2 - f, h0 + f, H - f, D / 2 - ft * 0.7, D / 2, board)
    b.box(-W * 0.45, W * 0.45, h0 - 0.02, h0 + 0.01, -D / 2, _frame_shift, frame)  # tray
    b.box(-W * 0.45, W * 0.45, 0.0, h0 - 0.02, -D / 2, -D / 2 + 0.01, frame)
    b.box(-W * 0.45, W * 0.45, 0.0, h0 - 0.02, _frame_shift - 0.01, _frame_shift, frame)


def box(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Cardboard box with a tape strip (sometimes with opened flaps)."""
    r = b.rng
    card = b.slot("card", CARDBOARD, "cardboard")
    tape = b.slot("tape", PLAIN, "cardboard")
    if r.random() < 0.3:
        fh = H * 0.3
        b.box(-W / 2, W / 2, 0.0, H - fh, -D / 2, D / 2, card)
        b.box(-W / 2, -W / 2 + 0.006, H - fh, H, -D / 2, D / 2, card)
        b.box(W / 2 - 0.006, W / 2, H - fh, H, -D / 2, D / 2, card)
        return
    b.box(-W / 2, W / 2, 0.0, H, -D / 2, D / 2, card)
    b.box(-0.025, 0.025, H, H + 0.002, -D / 2, D / 2, tape)


def sink(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Basin (open rim and bottom) with a faucet; on a pedestal when ``H`` is tall."""
    ceramic = b.slot("ceramic", CERAMIC, "ceramic")
    metal = b.slot("metal", METAL, "metal")
    bh = min(H, 0.2)
    h0 = H - bh
    if h0 > 0.1:
        b.box(-W * 0.15, W * 0.15, 0.0, h0, -D * 0.05, D * 0.3, ceramic)
    t = 0.04
    b.box(-W / 2, W / 2, h0, h0 + 0.03, -D / 2, D / 2, ceramic)
    b.box(-W / 2, -W / 2 + t, h0, H, -D / 2, D / 2, ceramic)
    b.box(W / 2 - t, W / 2, h0, H, -D / 2, D / 2, ceramic)
    b.box(-W / 2 + t, W / 2 - t, h0, H, -D / 2, -D / 2 + t, ceramic)
    b.box(-W / 2 + t, W / 2 - t, h0, H, D / 2 - t * 2.5, D / 2, ceramic)
    b.box(-0.015, 0.015, H, H + 0.15, D / 2 - t * 2, D / 2 - t, metal)
    b.box(-0.012, 0.012, H + 0.12, H + 0.15, D / 2 - t * 4, D / 2 - t * 2, metal)

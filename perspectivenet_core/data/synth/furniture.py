"""Part models of floor furniture: tables, desks, seating, beds, storage, toilets and bins.

Each builder takes a :class:`PartBuilder` and target full extents ``W`` (x), ``H``
(height), ``D`` (z, depth) in metres and adds parts inside ``[−W/2, W/2] × [0, H] ×
[−D/2, D/2]``; the front is −z (see parts.py).
"""
from __future__ import annotations

from .palettes import BOOKS, CERAMIC, FABRIC, METAL, PLASTIC, WOOD
from .parts import PartBuilder


def table(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Top on four legs (optional apron, lower shelf or a pedestal column)."""
    r = b.rng
    wood = b.slot("top", WOOD, "wood")
    legs = b.slot("legs", METAL, "metal") if r.random() < 0.35 else wood
    t = r.uniform(0.025, 0.05)
    b.box(-W / 2, W / 2, H - t, H, -D / 2, D / 2, wood)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)
    if b.category == "table" and r.random() < 0.15:  # pedestal table
        p = min(W, D) * 0.12
        b.box(-p / 2, p / 2, 0.04, H - t, -p / 2, p / 2, legs)
        b.box(-W * 0.3, W * 0.3, 0.0, 0.04, -D * 0.3, D * 0.3, legs)
        return
    lt = r.uniform(0.035, 0.07)
    inset = r.uniform(0.0, 0.06)
    b.legs(W / 2, D / 2, 0.0, H - t, lt, legs, inset)
    if r.random() < 0.5:  # apron boards under the top
        a, ah = inset + lt, min(0.09, H * 0.15)
        b.box(-W / 2 + a, W / 2 - a, H - t - ah, H - t, -D / 2 + inset, -D / 2 + inset + 0.02, wood)
        b.box(-W / 2 + a, W / 2 - a, H - t - ah, H - t, D / 2 - inset - 0.02, D / 2 - inset, wood)
    if b.category in ("coffee_table", "endtable") and r.random() < 0.6:  # lower shelf
        s = inset + lt
        h = H * r.uniform(0.15, 0.3)
        b.box(-W / 2 + s, W / 2 - s, h, h + 0.02, -D / 2 + s, D / 2 - s, wood)


def _drawer_stack(b: PartBuilder, x0: float, x1: float, h0: float, h1: float, z: float, n: int,
                  front: str, handle: str) -> None:
    """``n`` drawer fronts stacked between h0 and h1 at the plane z (front side), with handles."""
    gap = 0.008
    step = (h1 - h0) / n
    for i in range(n):
        lo, hi = h0 + i * step + gap, h0 + (i + 1) * step - gap
        b.box(x0 + gap, x1 - gap, lo, hi, z - 0.018, z, front)
        cx, ch, hw = (x0 + x1) / 2, (lo + hi) / 2, min(0.07, (x1 - x0) * 0.2)
        b.box(cx - hw, cx + hw, ch - 0.012, ch + 0.012, z - 0.04, z - 0.018, handle)


def desk(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Top, a drawer pedestal on one side, a panel or legs on the other, a modesty panel."""
    r = b.rng
    wood = b.slot("top", WOOD, "wood")
    body = b.slot("body", WOOD, "wood") if r.random() < 0.4 else wood
    handle = b.slot("handle", METAL, "metal")
    t = r.uniform(0.025, 0.045)
    b.box(-W / 2, W / 2, H - t, H, -D / 2, D / 2, wood)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)
    side = 1 if r.random() < 0.5 else -1
    pw = min(0.45, W * 0.35)
    px0, px1 = sorted((side * W / 2, side * (W / 2 - pw)))
    zf = -D / 2 + 0.02
    b.box(px0, px1, 0.0, H - t, zf, D / 2 - 0.02, body)  # pedestal carcass
    _drawer_stack(b, px0, px1, 0.05, H - t - 0.01, zf, int(r.integers(2, 4)), body, handle)
    if r.random() < 0.5:
        ox0, ox1 = sorted((-side * W / 2, -side * (W / 2 - 0.03)))
        b.box(ox0, ox1, 0.0, H - t, -D / 2 + 0.02, D / 2 - 0.02, body)  # side panel
    else:
        lt = 0.05
        x = -side * (W / 2 - lt / 2 - 0.01)
        for z in (-D / 2 + 0.04, D / 2 - 0.04):
            b.box(x - lt / 2, x + lt / 2, 0.0, H - t, z - lt / 2, z + lt / 2, body)
    lo, hi = sorted((side * (W / 2 - pw), -side * (W / 2 - 0.03)))
    b.box(lo, hi, H * 0.35, H - t, D / 2 - 0.04, D / 2 - 0.02, body)  # modesty panel


def chair(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Seat, back and legs (dining/classroom chair) or an office chair on a star base."""
    r = b.rng
    hs = H * r.uniform(0.5, 0.56)
    st = r.uniform(0.04, 0.07)
    if r.random() < 0.35:  # office chair
        frame = b.slot("frame", METAL, "dark")
        cover = b.slot("cover", FABRIC, "fabric")
        b.box(-W / 2, W / 2, 0.0, 0.05, -0.04, 0.04, frame)
        b.box(-0.04, 0.04, 0.0, 0.05, -D / 2, D / 2, frame)
        b.box(-0.03, 0.03, 0.05, hs - st, -0.03, 0.03, frame)
        b.box(-W * 0.42, W * 0.42, hs - st, hs, -D * 0.45, D * 0.3, cover)
        b.box(-W * 0.4, W * 0.4, hs + 0.12, H, D * 0.32, D * 0.42, cover)
        b.box(-0.025, 0.025, hs - st, hs + 0.14, D * 0.33, D * 0.4, frame)
        if r.random() < 0.6:  # armrests
            for s in (-1, 1):
                b.box(s * W * 0.45 - 0.025, s * W * 0.45 + 0.025, hs + 0.18, hs + 0.21, -D * 0.3, D * 0.15, frame)
                b.box(s * W * 0.45 - 0.015, s * W * 0.45 + 0.015, hs, hs + 0.18, -D * 0.05, D * 0.0, frame)
        b.support(-W * 0.4, W * 0.4, -D * 0.4, D * 0.25, hs)
        return
    wood = b.slot("frame", WOOD, "wood") if r.random() < 0.7 else b.slot("frame", METAL, "metal")
    seat = b.slot("seat", FABRIC, "fabric") if r.random() < 0.4 else wood
    lt = r.uniform(0.03, 0.05)
    bt = r.uniform(0.025, 0.05)
    b.box(-W / 2, W / 2, hs - st, hs, -D / 2, D / 2 - bt, seat)
    for sx in (-1, 1):  # front legs, then rear legs rising into the back posts
        x = sx * (W / 2 - lt / 2 - 0.01)
        b.box(x - lt / 2, x + lt / 2, 0.0, hs - st, -D / 2 + 0.01, -D / 2 + 0.01 + lt, wood)
        b.box(x - lt / 2, x + lt / 2, 0.0, H, D / 2 - bt, D / 2, wood)
    if r.random() < 0.5:  # solid back panel
        b.box(-W / 2 + lt + 0.01, W / 2 - lt - 0.01, hs + 0.12, H - 0.02, D / 2 - bt * 0.8, D / 2 - bt * 0.2, seat)
    else:  # two slats
        for h in (H - 0.12, hs + (H - hs) * 0.45):
            b.box(-W / 2 + lt + 0.01, W / 2 - lt - 0.01, h - 0.05, h + 0.05, D / 2 - bt * 0.8, D / 2 - bt * 0.2, wood)
    b.support(-W / 2, W / 2, -D / 2, D / 2 - bt, hs)


def stool(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Seat on three or four splayed-looking legs with a footrest ring."""
    r = b.rng
    wood = b.slot("frame", WOOD, "wood") if r.random() < 0.6 else b.slot("frame", METAL, "metal")
    seat = b.slot("seat", FABRIC, "fabric") if r.random() < 0.4 else wood
    st = r.uniform(0.04, 0.07)
    b.box(-W / 2, W / 2, H - st, H, -D / 2, D / 2, seat)
    lt = 0.035
    b.legs(W * 0.42, D * 0.42, 0.0, H - st, lt, wood)
    h = H * r.uniform(0.25, 0.4)
    b.box(-W * 0.4, W * 0.4, h, h + 0.02, -D * 0.42 + 0.005, -D * 0.42 + 0.025, wood)
    b.box(-W * 0.4, W * 0.4, h, h + 0.02, D * 0.42 - 0.025, D * 0.42 - 0.005, wood)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)


def sofa(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Base, seat cushions, back rest and arms on short feet (``sofa_chair``: one cushion)."""
    r = b.rng
    cover = b.slot("cover", FABRIC, "fabric")
    cushion = b.slot("cushion", FABRIC, "fabric") if r.random() < 0.3 else cover
    feet = b.slot("feet", WOOD, "wood")
    hs = min(0.46, H * 0.52)
    aw = min(W * 0.15, r.uniform(0.12, 0.25))
    bd = D * r.uniform(0.2, 0.3)
    foot = 0.06
    b.legs(W / 2, D / 2, 0.0, foot, 0.05, feet, 0.04)
    b.box(-W / 2 + aw, W / 2 - aw, foot, hs - 0.13, -D / 2, D / 2 - bd, cover)
    n = 1 if b.category == "sofa_chair" else int(r.integers(2, 4))
    cw = (W - 2 * aw) / n
    for i in range(n):
        x0 = -W / 2 + aw + i * cw
        b.box(x0 + 0.005, x0 + cw - 0.005, hs - 0.13, hs, -D / 2, D / 2 - bd, cushion)
    b.box(-W / 2, W / 2, foot, H, D / 2 - bd, D / 2, cover)  # back rest
    ah = hs + r.uniform(0.12, 0.22)
    for s in (-1, 1):
        b.box(s * W / 2, s * (W / 2 - aw), foot, min(ah, H), -D / 2, D / 2 - bd, cover)
    b.support(-W / 2 + aw, W / 2 - aw, -D / 2, D / 2 - bd, hs)


def bed(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Frame on feet, mattress and a headboard at the back (+z); optional footboard."""
    r = b.rng
    frame = b.slot("frame", WOOD, "wood") if r.random() < 0.7 else b.slot("frame", FABRIC, "fabric")
    linen = b.slot("mattress", FABRIC, "bedding")
    ht = r.uniform(0.04, 0.08)
    hf, top = r.uniform(0.05, 0.15), r.uniform(0.28, 0.4)
    mt = r.uniform(0.15, 0.25)
    b.legs(W / 2, D / 2 - ht / 2, 0.0, hf, 0.06, frame, 0.02)
    b.box(-W / 2, W / 2, hf, top, -D / 2, D / 2 - ht, frame)
    m = 0.02
    b.box(-W / 2 + m, W / 2 - m, top, top + mt, -D / 2 + m, D / 2 - ht, linen)
    if r.random() < 0.5:  # blanket over the front part
        blanket = b.slot("blanket", FABRIC, "bedding")
        b.box(-W / 2 + m * 0.5, W / 2 - m * 0.5, top + mt * 0.4, top + mt + 0.02, -D / 2 + m * 0.5, D * 0.15, blanket)
    b.box(-W / 2, W / 2, 0.0, max(H, top + mt + 0.3), D / 2 - ht, D / 2, frame)  # headboard
    if r.random() < 0.3:
        b.box(-W / 2, W / 2, 0.0, top + mt + 0.08, -D / 2, -D / 2 + ht * 0.7, frame)
    b.support(-W / 2 + m, W / 2 - m, D * 0.15, D / 2 - ht, top + mt)


def shelf(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Carcass with boards (``bookshelf``: back panel and rows of books on most boards)."""
    r = b.rng
    wood = b.slot("wood", WOOD, "wood")
    books = b.slot("books", BOOKS, "plastic")
    t = r.uniform(0.018, 0.03)
    is_book = b.category == "bookshelf"
    b.box(-W / 2, -W / 2 + t, 0.0, H, -D / 2, D / 2, wood)
    b.box(W / 2 - t, W / 2, 0.0, H, -D / 2, D / 2, wood)
    b.box(-W / 2 + t, W / 2 - t, H - t, H, -D / 2, D / 2, wood)
    b.box(-W / 2 + t, W / 2 - t, 0.0, 0.06, -D / 2 + 0.01, D / 2, wood)
    if is_book or r.random() < 0.5:
        b.box(-W / 2 + t, W / 2 - t, 0.06, H - t, D / 2 - 0.01, D / 2, wood)
    n = int(round((H - 0.06) / r.uniform(0.3, 0.4)))
    n = max(n, 2)
    step = (H - 0.06 - t) / n
    for i in range(n):
        h = 0.06 + i * step
        if i > 0:
            b.box(-W / 2 + t, W / 2 - t, h - t / 2, h + t / 2, -D / 2 + 0.005, D / 2 - 0.01, wood)
        if r.random() < (0.85 if is_book else 0.35):
            fill = r.uniform(0.3, 0.9) * (W - 2 * t)
            x0 = -W / 2 + t + r.uniform(0, W - 2 * t - fill)
            bh = min(step - 0.03, r.uniform(0.18, 0.28))
            b.box(x0, x0 + fill, h + t / 2, h + t / 2 + bh, -D / 2 + 0.04, D / 2 - 0.02, books)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)


def storage(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Carcass on a plinth or feet with drawers (dresser, night_stand, drawer) or doors (cabinet)."""
    r = b.rng
    body = b.slot("body", WOOD, "wood")
    front = b.slot("front", WOOD, "wood") if r.random() < 0.3 else body
    handle = b.slot("handle", METAL, "metal")
    base = r.uniform(0.04, 0.12)
    if r.random() < 0.5:
        b.legs(W / 2, D / 2, 0.0, base, 0.04, body, 0.02)
    else:
        b.box(-W / 2 + 0.03, W / 2 - 0.03, 0.0, base, -D / 2 + 0.04, D / 2 - 0.01, body)
    top_t = 0.025
    b.box(-W / 2, W / 2, H - top_t, H, -D / 2, D / 2, body)
    zf = -D / 2 + 0.02
    b.box(-W / 2 + 0.005, W / 2 - 0.005, base, H - top_t, zf, D / 2, body)
    if b.category == "cabinet":
        nd = 2 if W > 0.6 else 1
        dw = W / nd
        for i in range(nd):
            x0 = -W / 2 + i * dw
            b.box(x0 + 0.006, x0 + dw - 0.006, base + 0.01, H - top_t - 0.01, zf - 0.02, zf, front)
            hx = x0 + dw - 0.06 if i % 2 == 0 and nd == 2 else x0 + 0.06
            b.box(hx - 0.012, hx + 0.012, H * 0.45, H * 0.65, zf - 0.045, zf - 0.02, handle)
    elif b.category == "dresser" and W > 0.8:
        rows = int(r.integers(3, 5))
        _drawer_stack(b, -W / 2, 0.0, base, H - top_t, zf, rows, front, handle)
        _drawer_stack(b, 0.0, W / 2, base, H - top_t, zf, rows, front, handle)
    else:
        rows = {"night_stand": int(r.integers(1, 3)), "drawer": int(r.integers(3, 5))}.get(b.category, 3)
        h1 = H - top_t
        if b.category == "night_stand" and rows == 1:  # open slot above one drawer
            h1 = base + (H - top_t - base) * 0.5
        _drawer_stack(b, -W / 2, W / 2, base, h1, zf, rows, front, handle)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)


def toilet(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Pedestal, bowl, seat (and lid) and a tank at the back."""
    r = b.rng
    ceramic = b.slot("ceramic", CERAMIC, "ceramic")
    seat = b.slot("seat", PLASTIC, "ceramic") if r.random() < 0.7 else b.slot("seat", WOOD, "wood")
    td = D * 0.28
    hb = min(0.42, H * 0.55)
    b.box(-W * 0.28, W * 0.28, 0.0, hb * 0.6, -D / 2 + td * 0.6, D / 2 - td, ceramic)
    b.box(-W * 0.45, W * 0.45, hb * 0.55, hb - 0.03, -D / 2, D / 2 - td, ceramic)
    b.box(-W * 0.46, W * 0.46, hb - 0.03, hb, -D / 2, D / 2 - td - 0.02, seat)
    if r.random() < 0.4:  # lid up, leaning on the tank
        b.box(-W * 0.42, W * 0.42, hb, hb + 0.38, D / 2 - td - 0.04, D / 2 - td - 0.01, seat)
    b.box(-W / 2, W / 2, hb * 0.7, H, D / 2 - td, D / 2, ceramic)
    b.box(-0.02, 0.02, H, H + 0.015, D / 2 - td * 0.6, D / 2 - td * 0.4, ceramic)  # flush button


def bin_(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Open box: four walls and a bottom; recycle bins get a lid frame with an opening."""
    r = b.rng
    shell = b.slot("shell", PLASTIC, "bin") if r.random() < 0.75 else b.slot("shell", METAL, "metal")
    t = 0.012
    b.box(-W / 2, W / 2, 0.0, 0.02, -D / 2, D / 2, shell)
    b.box(-W / 2, -W / 2 + t, 0.0, H, -D / 2, D / 2, shell)
    b.box(W / 2 - t, W / 2, 0.0, H, -D / 2, D / 2, shell)
    b.box(-W / 2 + t, W / 2 - t, 0.0, H, -D / 2, -D / 2 + t, shell)
    b.box(-W / 2 + t, W / 2 - t, 0.0, H, D / 2 - t, D / 2, shell)
    if b.category == "recycle_bin":
        lid = b.slot("lid", PLASTIC, "bin")
        o = 0.01
        b.box(-W / 2 - o, W / 2 + o, H, H + 0.03, -D / 2 - o, -D / 2 + D * 0.3, lid)
        b.box(-W / 2 - o, W / 2 + o, H, H + 0.03, D / 2 - D * 0.3, D / 2 + o, lid)
        b.box(-W / 2 - o, -W / 2 + W * 0.2, H, H + 0.03, -D / 2 + D * 0.3, D / 2 - D * 0.3, lid)
        b.box(W / 2 - W * 0.2, W / 2 + o, H, H + 0.03, -D / 2 + D * 0.3, D / 2 - D * 0.3, lid)
    elif r.random() < 0.4:  # pedal
        b.box(-W * 0.2, W * 0.2, 0.01, 0.04, -D / 2 - 0.05, -D / 2, shell)

"""Part models of floor furniture: tables, desks, seating, beds, storage, toilets and bins.

Each builder takes a :class:`PartBuilder` and target full extents ``W`` (x), ``H``
(height), ``D`` (z, depth) in metres and adds parts inside ``[−W/2, W/2] × [0, H] ×
[−D/2, D/2]``; the front is −z (see parts.py).
"""
from __future__ import annotations

from .palettes import BOOKS, CERAMIC, METAL, PLASTIC, WOOD
from .parts import PartBuilder

#: Leg designs: square, round, tapered (narrower at the floor), turned (a round leg on a square block).
LEG_KINDS = ("square", "round", "tapered", "turned")
#: How much narrower a tapered leg is at the floor than at the top.
LEG_TAPER = 0.55


def leg(b: PartBuilder, cx: float, cz: float, h0: float, h1: float, t: float, slot: str, kind: str) -> None:
    """One leg of side ``t`` centred at (cx, cz) from h0 up to h1, of design ``kind`` (:data:`LEG_KINDS`)."""
    x0, x1, z0, z1 = cx - t / 2, cx + t / 2, cz - t / 2, cz + t / 2
    if kind == "square":
        b.box(x0, x1, h0, h1, z0, z1, slot)
    elif kind == "round":
        b.cylinder(x0, x1, h0, h1, z0, z1, slot)
    elif kind == "tapered":  # a cone is narrow at the top, so a tapered leg is an inverted cone: wide top
        b.cone(x0, x1, h0, h1, z0, z1, slot, 1.0 / LEG_TAPER)
    elif kind == "turned":
        block = min(0.12, (h1 - h0) * 0.25)
        b.box(x0, x1, h1 - block, h1, z0, z1, slot)
        b.cone(x0, x1, h0, h1 - block, z0, z1, slot, 1.0 / LEG_TAPER)
    else:
        raise ValueError(f"unknown leg kind {kind!r}; kinds are {', '.join(LEG_KINDS)}")


def four_legs(b: PartBuilder, x: float, z: float, h0: float, h1: float, t: float, slot: str, kind: str,
              inset: float = 0.0) -> None:
    """Four legs of design ``kind`` under the rectangle ``[−x, x] × [−z, z]`` (like PartBuilder.legs)."""
    for sx in (-1, 1):
        for sz in (-1, 1):
            leg(b, sx * (x - inset - t / 2), sz * (z - inset - t / 2), h0, h1, t, slot, kind)


def table(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Square or round top on four legs of a drawn design (optional apron, lower shelf) or a pedestal."""
    r = b.rng
    wood = b.slot("top", WOOD, "wood")
    legs = b.slot("legs", METAL, "metal") if r.random() < 0.35 else wood
    t = r.uniform(0.025, 0.05)
    round_top = r.random() < (0.2 if b.category == "table" else 0.3)
    if round_top:  # round or oval top: a flat cylinder in the W × D box
        b.cylinder(-W / 2, W / 2, H - t, H, -D / 2, D / 2, wood)
    else:
        b.box(-W / 2, W / 2, H - t, H, -D / 2, D / 2, wood)
    b.support(-W * 0.35 if round_top else -W / 2, W * 0.35 if round_top else W / 2,
              -D * 0.35 if round_top else -D / 2, D * 0.35 if round_top else D / 2, H)
    if b.category == "table" and r.random() < (0.4 if round_top else 0.12):  # pedestal table
        p = min(W, D) * r.uniform(0.08, 0.14)
        b.cylinder(-p / 2, p / 2, 0.04, H - t, -p / 2, p / 2, legs)
        b.cone(-W * 0.3, W * 0.3, 0.0, 0.06, -D * 0.3, D * 0.3, legs, r.uniform(0.3, 0.6))
        return
    kind = LEG_KINDS[int(r.integers(len(LEG_KINDS)))] if legs == wood else ("square", "round")[int(r.integers(2))]
    lt = r.uniform(0.035, 0.07)
    inset = min(W, D) * 0.14 if round_top else r.uniform(0.0, 0.06)
    four_legs(b, W / 2, D / 2, 0.0, H - t, lt, legs, kind, inset)
    if not round_top and r.random() < 0.5:  # apron boards under the top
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


def _handle(b: PartBuilder, cx: float, ch: float, z: float, w: float, slot: str, kind: str,
            vertical: bool = False) -> None:
    """A handle on the front plane z (front faces −z) at (cx, ch): a bar, a knob or a recessed grip."""
    if kind == "knob":
        b.cylinder(cx - 0.016, cx + 0.016, ch - 0.016, ch + 0.016, z - HANDLE_DEPTH, z, slot, axis="z")
    elif kind == "bar" and vertical:
        b.cylinder(cx - 0.008, cx + 0.008, ch - w, ch + w, z - HANDLE_DEPTH, z, slot)
    elif kind == "bar":
        b.cylinder(cx - w, cx + w, ch - 0.008, ch + 0.008, z - HANDLE_DEPTH, z, slot, axis="x")
    else:  # a cup / lip pull: a flat strip
        b.box(cx - w, cx + w, ch - 0.012, ch + 0.012, z - 0.022, z, slot)


#: Cabinets taller than this (m) may be china cabinets: glazed doors over shelves of dishes.
GLAZED_MIN_HEIGHT = 0.75
#: Share of those upper bodies that are open shelves of books and binders instead.
BOOK_HUTCH = 0.35
#: Share of cabinets with an open or glazed upper body: tall ones (china cabinets, office cabinets with
#: an open hutch) and low ones at least LOW_OPEN_MIN_WIDTH wide (sideboards and office credenzas with an
#: open compartment of books and binders over their doors).
UPPER_BODY_TALL, UPPER_BODY_LOW = 0.65, 0.4
LOW_OPEN_MIN_WIDTH = 0.6
#: At most this many plates and cups stand on a china cabinet's shelf (part count: rendering cost).
DISHES_PER_SHELF = 4
#: Share of night stands with one or two drawers that stand over an open shelf.
NIGHT_STAND_SHELF = 0.75
#: Brightness of the carcass seen through the seams between doors and drawers (a shadowed slit).
SEAM_SHADE = 0.3
#: Handle designs of storage furniture, drawn per object, and how far the deepest stands off its front.
HANDLES = ("bar", "knob", "pull")
HANDLE_DEPTH = 0.03


def _drawers(b: PartBuilder, x0: float, x1: float, h0: float, h1: float, z: float, n: int,
             front: str, handle: str, kind: str) -> None:
    """``n`` drawer fronts stacked between h0 and h1 on the front plane z, each with its handle(s)."""
    gap = 0.006
    step = (h1 - h0) / n
    for i in range(n):
        lo, hi = h0 + i * step + gap, h0 + (i + 1) * step - gap
        b.box(x0 + gap, x1 - gap, lo, hi, z - 0.02, z, front)
        cx, ch, w = (x0 + x1) / 2, (lo + hi) / 2 + (hi - lo) * 0.12, min(0.07, (x1 - x0) * 0.18)
        if kind == "knob" and x1 - x0 > 0.55:
            for f in (0.25, 0.75):
                _handle(b, x0 + (x1 - x0) * f, ch, z - 0.02, w, handle, kind)
        else:
            _handle(b, cx, ch, z - 0.02, w, handle, kind)


def _glazed_hutch(b: PartBuilder, cx: float, h0: float, h1: float, zf: float, zb: float, body: str,
                  books_only: bool = False) -> None:
    """The open upper body of a cabinet between h0 and h1: a china cabinet or an open hutch of binders.

    Sides, back, shelves with plates and cups behind glazed doors (their frames; the glass is not
    drawn), or open shelves of books and binders (always when ``books_only``).
    """
    r = b.rng
    t = 0.02
    inside = b.slot("inside", WOOD, "wood") if r.random() < 0.5 else body
    if books_only or r.random() < BOOK_HUTCH:
        books = b.slot("books", BOOKS, "plastic")
        for s in (-1, 1):
            b.box(s * cx, s * (cx - t), h0, h1, zf, zb - 0.005, body)
        b.box(-cx + t, cx - t, h0, h1, zb - 0.005 - t, zb - 0.005, inside)
        n = int(r.integers(1, 3))
        step = (h1 - h0) / n
        for i in range(n):
            h = h0 + i * step
            if i > 0:
                b.box(-cx + t, cx - t, h - t / 2, h + t / 2, zf, zb - 0.025, body)
            fill = r.uniform(0.4, 0.95) * (2 * cx - 2 * t)
            x0 = -cx + t + r.uniform(0.0, 2 * cx - 2 * t - fill)
            b.box(x0, x0 + fill, h + t / 2, h + t / 2 + min(step - 0.03, r.uniform(0.2, 0.3)), zf + 0.03,
                  zb - 0.03, books)
        return
    dish = b.slot("dish", CERAMIC, "ceramic")
    for s in (-1, 1):
        b.box(s * cx, s * (cx - t), h0, h1, zf, zb - 0.005, body)
    b.box(-cx + t, cx - t, h0, h1, zb - 0.005 - t, zb - 0.005, inside)  # back
    n = int(r.integers(2, 4))
    step = (h1 - h0) / n
    for i in range(n):
        h = h0 + i * step
        if i > 0:
            b.box(-cx + t, cx - t, h - t / 2, h + t / 2, zf + 0.01, zb - 0.025, body)
        x, hi = -cx + t + 0.03 + r.uniform(0.0, 0.15), h + t / 2
        for _ in range(DISHES_PER_SHELF):  # a row of standing plates and cups
            if x > cx - t - 0.26:
                break
            if r.random() < 0.6:
                d = min(step - 0.04, r.uniform(0.16, 0.24))
                zc = zb - 0.05
                b.cylinder(x, x + d, hi, hi + d, zc - 0.02, zc, dish, axis="z")
                x += d + r.uniform(0.01, 0.05)
            else:
                d = r.uniform(0.07, 0.1)
                zc = zf + (zb - zf) * 0.45
                b.cylinder(x, x + d, hi, hi + min(step - 0.04, d * r.uniform(0.8, 1.3)), zc - d / 2, zc + d / 2, dish)
                x += d + r.uniform(0.02, 0.06)
    nd = 1 if cx < 0.28 else 2
    dw, m = 2 * cx / nd, 0.045
    for i in range(nd):
        x0, x1 = -cx + i * dw + 0.004, -cx + (i + 1) * dw - 0.004
        for a, c in ((x0, x0 + m), (x1 - m, x1)):  # stiles
            b.box(a, c, h0 + 0.004, h1 - 0.004, zf - 0.02, zf, body)
        for a, c in ((h0 + 0.004, h0 + m), (h1 - m, h1 - 0.004)):  # rails
            b.box(x0 + m, x1 - m, a, c, zf - 0.02, zf, body)


def storage(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Carcass on a plinth or legs under an overhanging top, with drawers or doors.

    Dressers, night stands and drawers get drawer layouts, cabinets doors (solid or panelled, or a china
    cabinet's glazed upper part); fronts carry bar handles, knobs or pulls (:data:`HANDLES`).
    """
    r = b.rng
    body = b.slot("body", WOOD, "wood")
    front = b.slot("front", WOOD, "wood") if r.random() < 0.45 else body
    handle = b.slot("handle", METAL, "metal")
    kind = HANDLES[int(r.integers(len(HANDLES)))]
    top_t = r.uniform(0.02, 0.035)
    over = r.uniform(0.0, 0.025)  # the top overhangs the carcass at the sides and the front
    # Handles (3 cm) on fronts (2 cm) reach the front of the box, −D/2; the top overhangs the fronts by ``over``.
    zf = -D / 2 + HANDLE_DEPTH + 0.02  # the carcass front; fronts stand on it
    cx = W / 2 - over
    if r.random() < 0.45:
        base = r.uniform(0.08, 0.2)
        lk = ("square", "round", "tapered")[int(r.integers(3))]
        four_legs(b, cx, D / 2 - over / 2, 0.0, base, r.uniform(0.03, 0.05), body, lk, 0.015)
        b.box(-cx, cx, base, base + 0.02, zf, D / 2 - 0.005, body)  # bottom board
        base += 0.02
    else:
        base = r.uniform(0.04, 0.1)
        b.box(-cx + 0.02, cx - 0.02, 0.0, base, zf + 0.03, D / 2 - 0.01, body)  # recessed plinth
    b.box(-W / 2, W / 2, H - top_t, H, zf - 0.02 - over, D / 2, body)
    h1 = H - top_t - 0.005
    tall = H > GLAZED_MIN_HEIGHT
    glazed = (b.category == "cabinet" and (tall or W >= LOW_OPEN_MIN_WIDTH)
              and r.random() < (UPPER_BODY_TALL if tall else UPPER_BODY_LOW))
    hg = base + (h1 - base) * r.uniform(0.4, 0.55) if glazed else H - top_t
    rows = {"night_stand": int(r.integers(1, 4)), "drawer": int(r.integers(3, 6))}.get(b.category, 3)
    # Night stands: drawers over an open shelf (an open box: sides, a bottom, a back; books on it at times).
    niche = b.category == "night_stand" and rows < 3 and r.random() < NIGHT_STAND_SHELF
    hs = base + (h1 - base) * (0.45 if rows == 1 else 0.35) if niche else base
    if niche:
        t = 0.02
        for s in (-1, 1):
            b.box(s * cx, s * (cx - t), base, hs, zf, D / 2 - 0.005, body)
        b.box(-cx + t, cx - t, base, base + t, zf + 0.01, D / 2 - 0.005, body)  # its bottom
        b.box(-cx + t, cx - t, base + t, hs, D / 2 - 0.005 - t, D / 2 - 0.005, body)  # its back
        if r.random() < 0.5:
            books = b.slot("books", BOOKS, "plastic")
            fill = r.uniform(0.3, 0.8) * (2 * cx - 2 * t)
            x0 = -cx + t + r.uniform(0.0, 2 * cx - 2 * t - fill)
            b.box(x0, x0 + fill, base + t, base + t + min(hs - base - t - 0.03, r.uniform(0.04, 0.12)),
                  zf + 0.04, D / 2 - 0.03, books)  # a stack of books lying flat
    b.box(-cx, cx, hs, hg, zf, D / 2 - 0.005, body)
    b.box(-cx, cx, hs, hg, zf - 0.0015, zf, b.shadow_slot("seams", body, SEAM_SHADE))  # dark in the seams
    if glazed:  # a china cabinet / open hutch (tall) or an open compartment (low) over solid doors
        _glazed_hutch(b, cx, hg, H - top_t, zf, D / 2, body, books_only=not tall)
        h1 = hg - 0.005
    if b.category == "cabinet":
        nd = 1 if W < 0.55 else (2 if W < 1.3 or glazed or r.random() < 0.5 else 4)
        hd = base
        if not glazed and r.random() < 0.35:  # a row of drawers above the doors
            hd = h1 - min(0.18, (h1 - base) * 0.25)
            cols = max(1, nd // 2) if nd > 1 else 1
            cw = 2 * cx / cols
            for i in range(cols):
                _drawers(b, -cx + i * cw, -cx + (i + 1) * cw, hd, h1, zf, 1, front, handle, kind)
            h1 = hd
            hd = base
        dw = 2 * cx / nd
        panel = r.random() < 0.5
        for i in range(nd):
            x0 = -cx + i * dw
            b.box(x0 + 0.006, x0 + dw - 0.006, hd + 0.006, h1 - 0.006, zf - 0.02, zf, front)
            if panel:  # raised centre panel of a frame-and-panel door
                m = min(0.07, dw * 0.15)
                b.rounded(x0 + m, x0 + dw - m, hd + m, h1 - m, zf - 0.03, zf - 0.02, front, 0.3)
            hinge_left = i % 2 == 0 if nd > 1 else r.random() < 0.5
            hx = x0 + dw - 0.05 if hinge_left else x0 + 0.05
            _handle(b, hx, hd + (h1 - hd) * 0.6, zf - 0.02, 0.06, handle,
                    "bar" if kind == "pull" else kind, vertical=True)
    elif b.category == "dresser" and W > 0.8:
        rows = int(r.integers(3, 6))
        step = (h1 - base) / rows
        if r.random() < 0.5:  # two columns of drawers
            _drawers(b, -cx, 0.0, base, h1, zf, rows, front, handle, kind)
            _drawers(b, 0.0, cx, base, h1, zf, rows, front, handle, kind)
        else:  # full-width drawers under a row of two or three small ones
            _drawers(b, -cx, cx, base, h1 - step, zf, rows - 1, front, handle, kind)
            cols = int(r.integers(2, 4))
            cw = 2 * cx / cols
            for i in range(cols):
                _drawers(b, -cx + i * cw, -cx + (i + 1) * cw, h1 - step, h1, zf, 1, front, handle, kind)
    else:
        _drawers(b, -cx, cx, hs, h1, zf, rows, front, handle, kind)
    b.support(-W / 2, W / 2, -D / 2, D / 2, H)


def toilet(b: PartBuilder, W: float, H: float, D: float) -> None:
    """Pedestal, bowl, seat and lid (down or up) and a tank (or a flat cistern panel) at the back."""
    r = b.rng
    ceramic = b.slot("ceramic", CERAMIC, "ceramic")
    seat = b.slot("seat", PLASTIC, "ceramic") if r.random() < 0.75 else b.slot("seat", WOOD, "wood")
    metal = b.slot("button", METAL, "metal")
    td = D * r.uniform(0.22, 0.3)
    hb = min(0.43, H * 0.58)
    zt = D / 2 - td  # the tank's front
    wall_hung = r.random() < 0.2
    if wall_hung:  # concealed cistern: a flat panel behind a bowl off the floor
        b.rounded(-W * 0.3, W * 0.3, hb * 0.45, hb * 0.75, zt - 0.12, zt, ceramic, 0.4)
    else:
        taper = r.uniform(1.3, 1.8)
        b.cone(-W * 0.27, W * 0.27, 0.0, hb * 0.62, -D / 2 + td * 0.5, zt, ceramic, taper)
    b.cone(-W * 0.46, W * 0.46, hb * 0.5, hb - 0.035, -D / 2 + 0.01, zt + 0.02, ceramic, r.uniform(1.2, 1.5))
    b.rounded(-W * 0.44, W * 0.44, hb - 0.04, hb - 0.02, -D / 2 + 0.015, zt + 0.01, ceramic, 0.9)  # rim
    b.rounded(-W * 0.46, W * 0.46, hb - 0.02, hb, -D / 2, zt - 0.01, seat, 0.95)  # seat ring
    lid = r.random()
    if lid < 0.45:  # lid down
        b.rounded(-W * 0.44, W * 0.44, hb, hb + 0.02, -D / 2 + 0.01, zt - 0.02, seat, 0.95)
    elif lid < 0.8:  # lid up against the tank
        b.rounded(-W * 0.42, W * 0.42, hb + 0.01, hb + min(0.4, H - hb - 0.02), zt - 0.05, zt - 0.02, seat, 0.85)
    b.box(-W * 0.1, W * 0.1, hb - 0.02, hb + 0.01, zt - 0.02, zt, seat)  # hinge block
    if wall_hung:
        b.box(-W / 2, W / 2, 0.0, H, zt, D / 2, ceramic)
        b.rounded(-0.07, 0.07, H * 0.7, H * 0.7 + 0.1, zt - 0.012, zt, metal, 0.3)  # flush plate
        return
    tb = hb * r.uniform(0.7, 0.85)
    b.rounded(-W / 2 + 0.01, W / 2 - 0.01, tb, H - 0.03, zt, D / 2, ceramic, r.uniform(0.1, 0.3))
    button = r.random() < 0.6
    b.rounded(-W / 2, W / 2, H - 0.03, H - 0.008 if button else H, zt - 0.01, D / 2, ceramic, 0.2)  # tank lid
    if button:
        b.cylinder(-0.025, 0.025, H - 0.008, H, zt + td * 0.35, zt + td * 0.55, metal)  # push button
    else:
        b.cylinder(-W / 2 + 0.03, -W / 2 + 0.1, H - 0.09, H - 0.07, zt - 0.015, zt, metal, axis="x")  # lever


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

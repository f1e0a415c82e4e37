"""Procedural textures: cheap functions of a surface point in its part's (or the room's) frame.

Every function takes flat, channel-first arrays over the pixels of one material:
``base`` (3, N) colours, ``q`` (3, N) hit points in the part frame (metres, centred
on the part; the room counts as one part), ``axis`` (N,) the index of the face
normal's axis in that frame, ``size`` (3, N) the part's full size and ``phase`` (N,)
a per-part random number, and returns the albedo (3, N) float32. Patterns use sines and a sine hash; no
random state, so textures are deterministic given the scene.
"""
from __future__ import annotations

import numpy as np

from . import palettes as P


def _hash(x: np.ndarray) -> np.ndarray:
    """Pseudo-random value in [0, 1) per input value (classic sine hash)."""
    h = np.sin(x * np.float32(12.9898)) * np.float32(43758.5453)
    return h - np.floor(h)


def _along_longest(q: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Coordinate of each point along its part's longest axis."""
    longest = np.argmax(size, axis=0)
    return np.choose(longest, (q[0], q[1], q[2]))


def _face_uv(q: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two in-face coordinates of each point: (y, z), (x, z) or (x, y) for faces normal to x, y, z."""
    u = np.where(axis == 0, q[2], q[0])
    v = np.where(axis == 1, q[2], q[1])
    return u, v


def wood(base, q, axis, size, phase):
    """Grain stripes along the part's longest axis, warped by a slow sine."""
    g = _along_longest(q, size)
    across = q.sum(0) - g
    freq = 25.0 + 20.0 * _hash(phase)
    rings = np.sin(across * freq + 2.0 * np.sin(g * 2.3 + phase) + phase)
    fine = np.sin(across * 310.0 + g * 3.0 + 1.5 * np.sin(g * 11.0 + phase) + phase)
    mod = 0.86 + 0.14 * rings * rings + 0.04 * fine
    return base * mod[None]


def fabric(base, q, axis, size, phase):
    """Fine weave and soft low-frequency shading."""
    u, v = _face_uv(q, axis)
    weave = np.sin(u * 700.0) * np.sin(v * 700.0)
    slow = np.sin(u * 6.0 + phase) * np.sin(v * 5.0 + phase * 0.7)
    return base * (0.94 + 0.035 * weave + 0.05 * slow)[None]


def metal(base, q, axis, size, phase):
    """Brushed: faint streaks along the longest axis."""
    g = _along_longest(q, size)
    across = q.sum(0) - g
    return base * (0.95 + 0.05 * np.sin(across * 900.0 + phase))[None]


def leather(base, q, axis, size, phase):
    """Leather: soft creases (a few centimetres) and a fine pebbled grain, darker in the folds."""
    u, v = _face_uv(q, axis)
    crease = np.sin(u * 37.0 + 3.0 * np.sin(v * 11.0 + phase)) * np.sin(v * 29.0 + 2.0 * np.sin(u * 13.0))
    grain = _hash(np.floor(u * 400.0) * 1.7 + np.floor(v * 400.0) * 3.1 + phase)
    return base * (0.93 + 0.05 * crease + 0.04 * grain)[None]


def paper(base, q, axis, size, phase):
    """Lines of text on the large faces."""
    u, v = _face_uv(q, axis)
    line = (np.sin(v * 190.0 + phase) > 0.55) & (np.sin(u * 45.0 + phase * 3.0) > -0.6)
    margin = (np.abs(u) < size[0] * 0.38) & (np.abs(v) < np.maximum(size[1], size[2]) * 0.4)
    return base * np.where(line & margin & (axis != 0), 0.55, 1.0)[None].astype(np.float32)


def _rect(s: np.ndarray, t: np.ndarray, s0, t0, s1, t1) -> np.ndarray:
    """Points whose normalised face coordinates lie in ``[s0, s1] × [t0, t1]``."""
    return (s >= s0) & (s <= s1) & (t >= t0) & (t <= t1)


def _scenery(s: np.ndarray, t: np.ndarray, seed: np.ndarray) -> np.ndarray:
    """A bright landscape picture (3, N) over normalised coordinates: sky, hills or sea, a sun, a subject."""
    horizon = 0.4 + 0.25 * _hash(seed * 1.3)
    sky_top = np.stack([0.25 + 0.3 * _hash(seed + 1.0), 0.5 + 0.2 * _hash(seed + 2.0), 0.85 + 0.1 * _hash(seed)])
    sky = sky_top + (1.0 - sky_top) * (0.8 * t / horizon)[None]
    ground_col = np.stack([0.2 + 0.5 * _hash(seed + 4.0), 0.35 + 0.35 * _hash(seed + 5.0),
                           0.15 + 0.5 * _hash(seed + 6.0)])
    hill = horizon + 0.08 * np.sin(s * (4.0 + 6.0 * _hash(seed + 7.0)) + seed)
    ground = ground_col * (1.0 - 0.4 * np.clip((t - hill) / (1.0 - hill + 1e-3), 0.0, 1.0))[None]
    img = np.where((t > hill)[None], ground, sky)
    sx, sy = 0.2 + 0.6 * _hash(seed + 8.0), 0.15 + 0.15 * _hash(seed + 9.0)
    sun = (s - sx) ** 2 + ((t - sy) * 0.7) ** 2 < 0.006
    img = np.where(sun[None], np.float32(0.98), img)
    cx = 0.25 + 0.5 * _hash(seed + 10.0)  # a subject: a tree, a building or a person in front
    subj = (np.abs(s - cx) < 0.05 + 0.08 * _hash(seed + 11.0)) & (t > hill - 0.25 * _hash(seed + 12.0) - 0.1)
    subj_col = np.stack([0.15 + 0.6 * _hash(seed + k) for k in (13.0, 14.0, 15.0)])
    return np.where(subj[None], subj_col, img)


def screen(base, q, axis, size, phase):
    """What a screen shows on its front face (−z): a desktop with windows, a document, a web page, a picture.

    The mode follows the part's phase; one screen in twelve is off (dark glass with a faint sheen).
    Coordinates are normalised over the face: ``s`` 0..1 left to right, ``t`` 0..1 top to bottom.
    """
    s = q[0] / np.maximum(size[0], 1e-3) + 0.5
    t = q[1] / np.maximum(size[1], 1e-3) + 0.5
    h = _hash(np.floor(phase * 7.0) + 0.5)
    mode = np.floor(h * 12.0)  # 0..11: 0 off, 1-6 desktop, 7 document, 8-9 web page, 10-11 picture
    seed = np.floor(phase * 13.0)
    # Desktop: a wallpaper (gradient or scenery), one to three windows, a taskbar.
    wall_top = np.stack([0.1 + 0.3 * _hash(seed + 1.0), 0.3 + 0.3 * _hash(seed + 2.0), 0.6 + 0.35 * _hash(seed + 3.0)])
    paper_ = wall_top * (0.6 + 0.5 * t)[None] + np.float32(0.1) * np.sin(s * 5.0 + t * 3.0 + seed)[None]
    img = np.where((_hash(seed + 4.0) < 0.4)[None], _scenery(s, t, seed), paper_)
    title = np.stack([0.15 + 0.2 * _hash(seed + 5.0), 0.3 + 0.3 * _hash(seed + 6.0), 0.55 + 0.3 * _hash(seed + 7.0)])
    for k in range(3):
        w0 = 0.05 + 0.35 * _hash(seed + 11.0 * k + 20.0)
        h0 = 0.05 + 0.3 * _hash(seed + 11.0 * k + 21.0)
        w1 = np.minimum(w0 + 0.35 + 0.3 * _hash(seed + 11.0 * k + 22.0), 0.97)
        h1 = np.minimum(h0 + 0.3 + 0.35 * _hash(seed + 11.0 * k + 23.0), 0.9)
        shown = _hash(seed + 11.0 * k + 24.0) < (0.9 if k == 0 else 0.55)
        inside = shown & _rect(s, t, w0, h0, w1, h1)
        bar = inside & (t < h0 + 0.06)
        text = inside & ~bar & (np.sin((t - h0) * 140.0) > 0.3) & (s < w0 + (w1 - w0) * (0.5 + 0.4 * _hash(
            np.floor((t - h0) * 45.0) + seed))) & (s > w0 + 0.03)
        img = np.where(inside[None], np.float32(0.95), img)
        img = np.where(bar[None], title, img)
        img = np.where(text[None], np.float32(0.35), img)
    img = np.where((t > 0.95)[None], np.stack([0.1 + 0 * s, 0.12 + 0 * s, 0.16 + 0 * s]), img)
    # Document: a white page with a toolbar and lines of text.
    line = (np.sin(t * 150.0) > 0.2) & (s > 0.1) & (s < 0.3 + 0.6 * _hash(np.floor(t * 48.0) + seed)) & (t > 0.16)
    doc = np.where(line[None], np.float32(0.3), np.float32(0.97)) + 0 * base
    doc = np.where((t < 0.1)[None], title * 1.2, doc)
    doc = np.where(((t >= 0.1) & (t < 0.14))[None], np.float32(0.85), doc)
    # Web page: a coloured header, picture tiles and text columns.
    tile = _rect(s, t, 0.06, 0.2, 0.94, 0.55) & (np.sin(s * 18.0 + 1.0) > -0.7)
    tile_col = np.stack([_hash(np.floor(s * 3.0) + seed + k) * 0.7 + 0.2 for k in (30.0, 31.0, 32.0)])
    web = np.where(tile[None], tile_col, doc * 0 + np.float32(0.96))
    web_text = (t > 0.62) & (np.sin(t * 150.0) > 0.3) & (np.sin(s * 6.3) > -0.9) & (s > 0.06) & (s < 0.94)
    web = np.where(web_text[None], np.float32(0.4), web)
    web = np.where((t < 0.13)[None], title, web)
    pic = _scenery(s, t, seed + 50.0)
    off = base * np.float32(0.5) + np.float32(0.06) * np.clip(1.0 - s - t, 0.0, 1.0)[None]
    out = np.where((mode == 0)[None], off, np.where((mode <= 6)[None], img, np.where(
        (mode <= 7)[None], doc, np.where((mode <= 9)[None], web, pic))))
    return np.where((axis == 2)[None], out, base).clip(0.0, 1.0).astype(np.float32)


def photo(base, q, axis, size, phase):
    """A photograph on the large face: a landscape, a portrait (a head and shoulders) or a group of blocks."""
    u, v = _face_uv(q, axis)
    big = np.maximum(size[0], 1e-3), np.maximum(np.where(axis == 1, size[2], size[1]), 1e-3)
    s, t = u / big[0] + 0.5, v / big[1] + 0.5
    seed = np.floor(phase * 13.0)
    mode = np.floor(_hash(seed + 0.5) * 3.0)
    land = _scenery(s, t, seed)
    bg = np.stack([0.3 + 0.5 * _hash(seed + k) for k in (1.0, 2.0, 3.0)]) * (0.7 + 0.3 * t)[None]
    skin = np.stack([0.85 + 0 * s, 0.65 + 0.1 * _hash(seed + 4.0) + 0 * s, 0.5 + 0.1 * _hash(seed + 5.0) + 0 * s])
    skin = skin * (0.55 + 0.45 * _hash(seed + 6.0))
    head = (s - 0.5) ** 2 / 0.02 + (t - 0.38) ** 2 / 0.035 < 1.0
    hair = ((s - 0.5) ** 2 / 0.025 + (t - 0.3) ** 2 / 0.03 < 1.0) & ~head | (head & (t < 0.26))
    body = ((s - 0.5) ** 2 / 0.09 + (t - 1.0) ** 2 / 0.16 < 1.0)
    shirt = np.stack([_hash(seed + k) * 0.8 + 0.1 for k in (7.0, 8.0, 9.0)])
    portrait = np.where(body[None], shirt, np.where(hair[None], np.float32(0.12) + 0.2 * skin,
                                                    np.where(head[None], skin, bg)))
    cu, cv = np.floor(s * 4.0), np.floor(t * 3.0)
    blocks = np.stack([_hash(cu * 7.1 + cv * 3.3 + seed + k) for k in (0.0, 1.7, 3.9)]) * 0.7 + 0.2
    blocks = blocks * (0.8 + 0.2 * np.sin(s * 20.0 + t * 9.0))[None]
    out = np.where((mode == 0)[None], land, np.where((mode == 1)[None], portrait, blocks))
    return np.clip(out, 0.0, 1.0).astype(np.float32)


def paint(base, q, axis, size, phase):
    """A painting: smooth colour fields mixed from three sinusoids per channel."""
    u, v = _face_uv(q, axis)
    chans = [0.5 + 0.25 * np.sin(u * (3 + k) + phase * (1 + k)) + 0.2 * np.sin(v * (4 + 2 * k) - phase)
             for k in range(3)]
    return np.clip(np.stack(chans), 0.05, 1.0).astype(np.float32)


def books(base, q, axis, size, phase):
    """Book spines: a random colour and height step per book along x."""
    k = np.floor(q[0] / 0.032 + phase)
    col = np.stack([_hash(k * 1.31 + s) for s in (0.0, 5.3, 9.1)])
    col = 0.12 + 0.3 * col + 0.25 * col.mean(0, keepdims=True)
    band = np.sin(q[1] * 60.0 + k) > 0.9  # titles
    return np.where(band[None], col * 1.3, col).clip(0, 1).astype(np.float32)


def keys(base, q, axis, size, phase):
    """A grid of light keys separated by dark gaps on the top face."""
    kx, kz = np.abs(np.sin(q[0] * 165.0)), np.abs(np.sin(q[2] * 165.0))
    key = (kx > 0.35) & (kz > 0.35) & (axis == 1)
    return np.where(key[None], np.maximum(base * 3.0, 0.55), base).clip(0, 1).astype(np.float32)


def board(base, q, axis, size, phase):
    """Whiteboard with a few rows of handwriting-like marker dashes and a sketch line."""
    u, v = _face_uv(q, axis)
    row = np.floor(v / 0.09)
    written = (_hash(row * 3.1 + phase) < 0.45) & (np.abs(v - (row + 0.5) * 0.09) < 0.012)
    dash = np.sin(u * 70.0 + 5.0 * _hash(row + phase)) > -0.2
    left = u < (_hash(row * 7.7 + phase) - 0.3) * size[0]
    sketch = np.abs(np.sin(u * 4.0 + phase) * 0.12 - v + 0.25 * size[1] * (_hash(phase) - 0.5)) < 0.007
    ink = np.where(_hash(phase * 1.7) < 0.5, np.float32(0.2), np.float32(0.6))
    colour = np.stack([np.full_like(u, 0.15), np.full_like(u, 0.2), ink])
    return np.where(((written & dash & left) | sketch)[None], colour, base).astype(np.float32)


def cardboard(base, q, axis, size, phase):
    """Corrugated cardboard: faint ripple and blotches."""
    u, v = _face_uv(q, axis)
    return base * (0.95 + 0.03 * np.sin(u * 120.0) + 0.04 * np.sin(u * 9 + v * 7 + phase))[None]


def floor_tiles(base, q, axis, size, phase):
    """Square tiles with grout lines and a per-tile shade."""
    s = 0.3 + 0.3 * (phase % 1.0)
    x, z = q[0] / s, q[2] / s
    grout = (x - np.floor(x) < 0.03) | (z - np.floor(z) < 0.03)
    shade = 0.92 + 0.08 * _hash(np.floor(x) * 3.7 + np.floor(z) * 11.3)
    return np.where(grout[None], base * 0.6, base * shade[None]).astype(np.float32)


def floor_parquet(base, q, axis, size, phase):
    """Planks along room x with staggered ends, per-plank shade and grain."""
    w, length = 0.12 + 0.08 * (phase % 1.0), 1.0
    row = np.floor(q[2] / w)
    xs = q[0] / length + _hash(row) * 3.0
    plank = np.floor(xs)
    seam = (q[2] / w - row < 0.04) | (xs - plank < 0.005)
    shade = 0.8 + 0.25 * _hash(plank * 5.1 + row * 1.7)
    grain = 1.0 + 0.05 * np.sin(q[2] * 300.0 + 3.0 * np.sin(q[0] * 2.0 + plank))
    return np.where(seam[None], base * 0.55, base * (shade * grain)[None]).astype(np.float32)


def carpet(base, q, axis, size, phase):
    """Pile noise."""
    n = _hash(np.floor(q[0] * 300.0) * 1.7 + np.floor(q[2] * 300.0) * 3.1)
    return base * (0.9 + 0.15 * n)[None]


def window(base, q, axis, size, phase):
    """Bright sky through the glass: a vertical gradient with a hazy horizon."""
    u, v = _face_uv(q, axis)
    t = np.clip(0.5 - v / np.maximum(size[1], 0.1), 0.0, 1.0)
    sky = np.stack([0.75 + 0.2 * t, 0.85 + 0.12 * t, 0.95 + 0.05 * t + 0 * u])
    return sky.astype(np.float32)


def glow(base, q, axis, size, phase):
    """A lit diffuser: near white, tinted by its base colour."""
    return (0.75 + 0.25 * base).astype(np.float32)


def plain(base, q, axis, size, phase):
    """Uniform colour."""
    return base


#: Texture function of each material id (palettes.py).
TEXTURES = {
    P.PLAIN: plain, P.WOOD: wood, P.FABRIC: fabric, P.METAL: metal, P.PLASTIC: plain, P.PAPER: paper,
    P.SCREEN: screen, P.PHOTO: photo, P.PAINT: paint, P.BOOKS: books, P.CERAMIC: plain, P.BOARD: board,
    P.CARDBOARD: cardboard, P.KEYS: keys, P.WALL: plain, P.FLOOR_TILES: floor_tiles,
    P.FLOOR_PARQUET: floor_parquet, P.FLOOR_CARPET: carpet, P.CEILING: plain, P.WINDOW: window, P.GLOW: glow,
    P.LEATHER: leather, P.BRUSHED_METAL: metal, P.GLASS: plain,
}
#: Materials that emit light (screens that are on) keep part of their albedo unlit.
EMISSIVE = {P.SCREEN, P.WINDOW, P.GLOW}

"""Materials and colour palettes shared between classes.

Palettes overlap on purpose (a wooden chair, table and shelf share the wood
palette; fabric is shared by sofas, beds, pillows and chairs), so that the classes
are told apart by shape and context rather than by colour.
"""
from __future__ import annotations

import numpy as np

# Material ids: the texture function applied to a surface (see textures.py).
PLAIN, WOOD, FABRIC, METAL, PLASTIC, PAPER, SCREEN, PHOTO, PAINT, BOOKS, CERAMIC, BOARD, CARDBOARD, KEYS = range(14)
# Room surfaces and fixtures.
WALL, FLOOR_TILES, FLOOR_PARQUET, FLOOR_CARPET, CEILING, WINDOW, GLOW = range(14, 21)
# Appended later (ids after the room's, so the ones above keep their numbers).
LEATHER, BRUSHED_METAL, GLASS = range(21, 24)
NUM_MATERIALS = 24

#: Specular reflectance per material id: ``(strength, glossiness)`` of a normalised Blinn-Phong lobe
#: (strength ≈ the reflectance at normal incidence: 0.02–0.1 for dielectrics, 0.4–0.6 for metals;
#: glossiness the exponent: 10 a dull sheen, 300 a mirror-like glint). Absent: fully matte.
REFLECTANCE: dict[int, tuple[float, float]] = {
    PLAIN: (0.03, 20.0), WOOD: (0.05, 40.0), METAL: (0.5, 80.0), PLASTIC: (0.07, 60.0), SCREEN: (0.2, 250.0),
    PHOTO: (0.04, 80.0), PAINT: (0.02, 15.0), BOOKS: (0.02, 20.0), CERAMIC: (0.12, 150.0), BOARD: (0.1, 100.0),
    KEYS: (0.04, 40.0), FLOOR_TILES: (0.1, 90.0), FLOOR_PARQUET: (0.07, 50.0),
    LEATHER: (0.1, 30.0), BRUSHED_METAL: (0.4, 25.0), GLASS: (0.25, 300.0),
}
#: Metals: the specular lobe takes the albedo's colour and the diffuse part is weak.
METALLIC = frozenset({METAL, BRUSHED_METAL})

#: Base colours (linear-ish RGB in [0, 1]) per palette name.
PALETTES: dict[str, tuple[tuple[float, float, float], ...]] = {
    "wood": ((0.72, 0.55, 0.36), (0.42, 0.27, 0.16), (0.56, 0.32, 0.20), (0.82, 0.67, 0.47),
             (0.88, 0.86, 0.82), (0.20, 0.18, 0.16), (0.60, 0.58, 0.55), (0.65, 0.45, 0.28)),
    "fabric": ((0.55, 0.55, 0.57), (0.78, 0.72, 0.62), (0.20, 0.26, 0.42), (0.25, 0.38, 0.30),
               (0.60, 0.20, 0.18), (0.42, 0.30, 0.22), (0.88, 0.85, 0.78), (0.20, 0.45, 0.50),
               (0.25, 0.25, 0.27), (0.70, 0.55, 0.35)),
    "bedding": ((0.93, 0.93, 0.92), (0.85, 0.88, 0.93), (0.90, 0.84, 0.75), (0.65, 0.70, 0.78),
                (0.80, 0.60, 0.60), (0.55, 0.55, 0.57), (0.70, 0.78, 0.68)),
    "metal": ((0.75, 0.76, 0.78), (0.15, 0.15, 0.16), (0.40, 0.41, 0.43), (0.90, 0.90, 0.90), (0.70, 0.58, 0.35)),
    "plastic": ((0.92, 0.92, 0.90), (0.12, 0.12, 0.13), (0.50, 0.50, 0.52), (0.20, 0.40, 0.70),
                (0.25, 0.55, 0.30), (0.82, 0.78, 0.68), (0.70, 0.25, 0.20)),
    "dark": ((0.08, 0.08, 0.09), (0.15, 0.15, 0.16), (0.30, 0.30, 0.32), (0.85, 0.85, 0.85)),
    "ceramic": ((0.95, 0.95, 0.94), (0.90, 0.90, 0.88), (0.85, 0.87, 0.90)),
    "paper": ((0.96, 0.96, 0.94), (0.93, 0.92, 0.86), (0.95, 0.93, 0.80), (0.85, 0.90, 0.95)),
    "cardboard": ((0.66, 0.50, 0.33), (0.72, 0.58, 0.40), (0.58, 0.44, 0.30), (0.90, 0.88, 0.84)),
    "lampshade": ((0.95, 0.92, 0.82), (0.90, 0.88, 0.85), (0.80, 0.70, 0.55), (0.30, 0.30, 0.32), (0.75, 0.82, 0.80)),
    "frame": ((0.10, 0.10, 0.10), (0.75, 0.76, 0.78), (0.55, 0.40, 0.20), (0.92, 0.92, 0.90), (0.70, 0.55, 0.25)),
    "bin": ((0.20, 0.40, 0.70), (0.25, 0.55, 0.30), (0.50, 0.50, 0.52), (0.12, 0.12, 0.13), (0.92, 0.92, 0.90),
            (0.75, 0.76, 0.78)),
    "wall": ((0.92, 0.91, 0.88), (0.88, 0.86, 0.80), (0.80, 0.84, 0.86), (0.85, 0.80, 0.72), (0.75, 0.78, 0.72),
             (0.95, 0.95, 0.95), (0.70, 0.70, 0.72), (0.86, 0.76, 0.70)),
    "floor_wood": ((0.62, 0.45, 0.28), (0.45, 0.30, 0.18), (0.75, 0.62, 0.45), (0.55, 0.50, 0.45)),
    "floor_tiles": ((0.85, 0.84, 0.80), (0.60, 0.60, 0.60), (0.75, 0.70, 0.62), (0.35, 0.35, 0.36)),
    "carpet": ((0.45, 0.45, 0.48), (0.55, 0.45, 0.35), (0.30, 0.35, 0.45), (0.65, 0.60, 0.52), (0.40, 0.28, 0.25)),
    # Leather upholstery (sofas, office chairs): black, browns, tan, oxblood, cream.
    "leather": ((0.07, 0.06, 0.06), (0.30, 0.17, 0.10), (0.45, 0.27, 0.15), (0.62, 0.42, 0.25),
                (0.35, 0.10, 0.09), (0.80, 0.74, 0.64)),
    # Small objects (smallobjects.py, lamps.py, sinks.py).
    "bulb": ((1.0, 0.92, 0.75), (1.0, 0.97, 0.9), (1.0, 0.88, 0.65)),
    "shade_inside": ((0.45, 0.42, 0.36), (0.35, 0.33, 0.30), (0.55, 0.50, 0.42)),
    "lamp_base": ((0.92, 0.92, 0.90), (0.15, 0.15, 0.16), (0.60, 0.35, 0.22), (0.25, 0.40, 0.55), (0.78, 0.70, 0.55),
                  (0.45, 0.55, 0.45), (0.70, 0.58, 0.35)),
    "laptop": ((0.75, 0.76, 0.78), (0.62, 0.63, 0.66), (0.15, 0.15, 0.16), (0.25, 0.26, 0.28), (0.90, 0.90, 0.90)),
    "chrome": ((0.80, 0.81, 0.83), (0.70, 0.71, 0.73), (0.60, 0.61, 0.63)),
    "vanity": ((0.92, 0.91, 0.88), (0.95, 0.95, 0.94), (0.42, 0.27, 0.16), (0.72, 0.55, 0.36), (0.82, 0.67, 0.47),
               (0.75, 0.76, 0.74)),
    "led": ((0.3, 0.6, 1.0), (1.0, 1.0, 1.0), (0.4, 1.0, 0.5)),
    "tape": ((0.78, 0.62, 0.42), (0.85, 0.80, 0.70), (0.85, 0.85, 0.80)),
    "basin_inside": ((0.78, 0.78, 0.77), (0.74, 0.75, 0.77)),
    "basin_floor": ((0.62, 0.62, 0.62), (0.58, 0.59, 0.61)),
    "marker": ((0.10, 0.10, 0.12), (0.15, 0.25, 0.70), (0.75, 0.15, 0.12), (0.15, 0.55, 0.25)),
}


def pick_colour(rng: np.random.Generator, palette: str, jitter: float = 0.06) -> np.ndarray:
    """One colour (3,) float32 from ``palette``, with a small per-object brightness/tint jitter."""
    colours = PALETTES[palette]
    base = np.asarray(colours[int(rng.integers(len(colours)))], dtype=np.float64)
    scale = 1.0 + rng.uniform(-jitter, jitter) + rng.uniform(-jitter / 2, jitter / 2, 3)
    return np.clip(base * scale, 0.0, 1.0).astype(np.float32)

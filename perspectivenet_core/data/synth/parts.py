"""Objects built from parts: boxes in the object's frame, all yawed with the object.

Convention: the object frame has x to the object's right, y down (as L) and z to
its back; the *front* of an object (a chair's seat edge, a shelf's open side, a
monitor's screen) faces −z, so at yaw 0 it faces a camera looking along +z.
Authoring uses heights above the floor (``h``, up); :meth:`PartBuilder.finish`
converts to y-down coordinates centred on the tight hull of the parts, so the
object's Box3D is ``(hull centre in L, hull extents, yaw)``.

Every part is a box with a *shape* inside it (:data:`SHAPES`): the box itself, or a
solid inscribed in it that touches all of the box's faces, so a part's box stays
its tight hull whatever its shape (and the object's Box3D stays the hull of the
part boxes). Curved shapes are what makes a lamp shade a shade and a cushion soft.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .palettes import pick_colour

#: Part shapes, each inscribed in its part box (half sizes ``a, b, c`` along x, y, z; y is height):
#: ``BOX`` the box; ``CYLINDER`` a vertical elliptic cylinder (x–z section inscribed in the box's);
#: ``ROUNDED`` the box ∩ an ellipsoid with semi-axes ``(a, b, c)·(√3 − param·(√3 − 1))``: param 0
#: is the box, 1 the inscribed ellipsoid (a pillow), 0.3–0.6 a cushion with soft edges;
#: ``CONE`` a vertical truncated elliptic cone, bottom section inscribed in the box's, top section
#: ``param`` times as wide (param < 1: narrow at the top, a lamp shade; > 1: wide at the top, its
#: radii scaled so the top fills the box); ``CYLINDER_X`` / ``CYLINDER_Z`` horizontal cylinders along
#: x / z (a bolster, a rail, a tap's spout).
BOX, CYLINDER, ROUNDED, CONE, CYLINDER_X, CYLINDER_Z = range(6)
SHAPES = ("box", "cylinder", "rounded", "cone", "cylinder_x", "cylinder_z")


@dataclass
class ObjectModel:
    """An object's parts, materials and support surfaces, in its own (hull-centred) frame."""

    category: str
    parts: np.ndarray  # (P, 6) float64: centre (x, y, z) and full size (sx, sy, sz), object frame
    materials: np.ndarray  # (P,) int32 material ids (palettes.py)
    colours: np.ndarray  # (P, 3) float32 base colours in [0, 1]
    phases: np.ndarray  # (P,) float32 per-part texture phase
    extents: np.ndarray  # (3,) float64 (dx, dy, dz): the tight hull of the parts
    # Horizontal surfaces other objects may rest on: (x0, x1, z0, z1, y) in the object frame.
    supports: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    shapes: np.ndarray | None = None  # (P,) int8 shape per part (BOX, CYLINDER, …); None: all boxes
    params: np.ndarray | None = None  # (P,) float32 shape parameter (ROUNDED's roundness, CONE's taper)

    def __post_init__(self) -> None:
        n = len(self.parts)
        if self.shapes is None:
            self.shapes = np.zeros(n, dtype=np.int8)
        if self.params is None:
            self.params = np.zeros(n, dtype=np.float32)


class PartBuilder:
    """Collects boxes given as ``x0..x1`` (right), ``h0..h1`` (height above floor), ``z0..z1`` (back)."""

    def __init__(self, category: str, rng: np.random.Generator) -> None:
        self.category = category
        self.rng = rng
        self._boxes: list[tuple[float, ...]] = []
        self._mats: list[int] = []
        self._shapes: list[tuple[int, float]] = []
        self._cols: list[np.ndarray] = []
        self._supports: list[tuple[float, ...]] = []
        self._slots: dict[str, tuple[int, np.ndarray]] = {}

    def slot(self, name: str, material: int, palette: str) -> str:
        """Define a named surface (material + one colour drawn from ``palette``) shared by parts."""
        self._slots[name] = (material, pick_colour(self.rng, palette))
        return name

    def shadow_slot(self, name: str, of: str, factor: float) -> str:
        """A surface of ``of``'s material and colour darkened by ``factor``.

        For the shadowed inside seen through narrow gaps (door and drawer seams), which the renderer's
        ambient occlusion does not darken.
        """
        material, colour = self._slots[of]
        self._slots[name] = (material, (colour * factor).astype(colour.dtype))
        return name

    def box(self, x0: float, x1: float, h0: float, h1: float, z0: float, z1: float, slot: str,
            shape: int = BOX, param: float = 0.0) -> None:
        """Add one part spanning the given ranges, with the surface of ``slot`` and a shape (see :data:`SHAPES`)."""
        if not 0 <= shape < len(SHAPES):
            raise ValueError(f"unknown part shape {shape!r}; shapes are 0..{len(SHAPES) - 1} ({', '.join(SHAPES)})")
        if shape == ROUNDED and not 0.0 <= param <= 1.0:
            raise ValueError(f"a rounded part's roundness must be in [0, 1]; got {param!r}")
        if shape == CONE and not param > 0.0:
            raise ValueError(f"a cone's taper (top width / bottom width) must be > 0; got {param!r}")
        material, colour = self._slots[slot]
        self._boxes.append((min(x0, x1), max(x0, x1), min(h0, h1), max(h0, h1), min(z0, z1), max(z0, z1)))
        self._mats.append(material)
        self._cols.append(colour)
        self._shapes.append((shape, float(param)))

    def cylinder(self, x0: float, x1: float, h0: float, h1: float, z0: float, z1: float, slot: str,
                 axis: str = "y") -> None:
        """A cylinder inscribed in the box, its axis vertical (``"y"``) or along ``"x"`` or ``"z"``."""
        shape = {"y": CYLINDER, "x": CYLINDER_X, "z": CYLINDER_Z}[axis]
        self.box(x0, x1, h0, h1, z0, z1, slot, shape)

    def rounded(self, x0: float, x1: float, h0: float, h1: float, z0: float, z1: float, slot: str,
                roundness: float = 0.4) -> None:
        """A box with soft rounded edges (roundness 0: the box; 1: the inscribed ellipsoid)."""
        self.box(x0, x1, h0, h1, z0, z1, slot, ROUNDED, roundness)

    def cone(self, x0: float, x1: float, h0: float, h1: float, z0: float, z1: float, slot: str,
             taper: float) -> None:
        """A vertical truncated cone inscribed in the box: top width = ``taper`` × bottom width."""
        self.box(x0, x1, h0, h1, z0, z1, slot, CONE, taper)

    def support(self, x0: float, x1: float, z0: float, z1: float, h: float) -> None:
        """Declare a horizontal surface at height ``h`` where other objects may rest."""
        self._supports.append((x0, x1, z0, z1, h))

    def legs(self, x: float, z: float, h0: float, h1: float, t: float, slot: str,
             inset: float = 0.0) -> None:
        """Four square legs of side ``t`` under the rectangle ``[−x, x] × [−z, z]``."""
        for sx in (-1, 1):
            for sz in (-1, 1):
                cx, cz = sx * (x - inset - t / 2), sz * (z - inset - t / 2)
                self.box(cx - t / 2, cx + t / 2, h0, h1, cz - t / 2, cz + t / 2, slot)

    def finish(self) -> ObjectModel:
        """Parts centred on their tight hull, y down."""
        b = np.asarray(self._boxes, dtype=np.float64)
        lo = np.stack([b[:, 0], -b[:, 3], b[:, 4]], 1)  # y = −h
        hi = np.stack([b[:, 1], -b[:, 2], b[:, 5]], 1)
        hull_lo, hull_hi = lo.min(0), hi.max(0)
        centre = (hull_lo + hull_hi) / 2
        parts = np.concatenate([(lo + hi) / 2 - centre, hi - lo], 1)
        supports = [(x0 - centre[0], x1 - centre[0], z0 - centre[2], z1 - centre[2], -h - centre[1])
                    for x0, x1, z0, z1, h in self._supports]
        n = len(self._boxes)
        return ObjectModel(
            category=self.category, parts=parts, materials=np.asarray(self._mats, dtype=np.int32),
            colours=np.stack(self._cols).astype(np.float32),
            phases=self.rng.uniform(0.0, 100.0, n).astype(np.float32),
            extents=hull_hi - hull_lo, supports=supports,
            shapes=np.asarray([sh for sh, _ in self._shapes], dtype=np.int8),
            params=np.asarray([pa for _, pa in self._shapes], dtype=np.float32),
        )

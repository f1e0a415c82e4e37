"""Scene composition: room themes, furniture groups and what stands on what.

A scene draws a room theme (bedroom, office, living room, bathroom, classroom,
dining room, or, with ``SynthConfig.mixed_room_prob``, any mix), then places
*anchor* furniture with its dependents (a desk with its chair, monitor, keyboard,
lamp; a bed with pillows and night stands; a sofa with pillows and a coffee table;
a table with chairs), then free-standing and wall objects, until the scene holds
its drawn number of objects or no more placements succeed.
"""
from __future__ import annotations

import math

import numpy as np

from ...categories import CLASSES
from .camera import Camera
from .clutter import NUM_FIXTURES, door, window
from .config import SynthConfig
from .models import build_object
from .placement import Layout, Placed, Room

#: Room themes: category → relative weight of being drawn as a primary object.
THEMES: dict[str, dict[str, float]] = {
    "bedroom": {"bed": 4, "night_stand": 1.5, "dresser": 1.5, "drawer": 1, "lamp": 1, "painting": 1.5, "picture": 1.5,
                "chair": 1, "desk": 1, "cabinet": 1, "shelf": 0.5, "box": 0.7, "garbage_bin": 0.5, "sofa_chair": 0.5},
    "office": {"desk": 4, "chair": 2, "bookshelf": 1.2, "shelf": 1, "cabinet": 1.2, "whiteboard": 1, "recycle_bin": 1,
               "garbage_bin": 1, "box": 1, "cpu": 0.5, "drawer": 0.7, "table": 0.7, "picture": 0.7, "lamp": 0.3},
    "living": {"sofa": 4, "sofa_chair": 2, "coffee_table": 2, "endtable": 1.5, "lamp": 1.2, "shelf": 1,
               "bookshelf": 1, "painting": 1.5, "picture": 1, "cabinet": 1, "stool": 0.5, "box": 0.5, "chair": 0.7},
    "bathroom": {"toilet": 4, "sink": 3, "cabinet": 1.5, "garbage_bin": 1.5, "shelf": 0.7, "drawer": 0.5,
                 "picture": 0.7, "box": 0.5, "stool": 0.3},
    "classroom": {"table": 3, "desk": 1.5, "chair": 3, "whiteboard": 2, "recycle_bin": 1, "garbage_bin": 1,
                  "cabinet": 1, "bookshelf": 1, "stool": 0.7, "box": 0.7, "painting": 0.3},
    "dining": {"table": 4, "chair": 2.5, "stool": 1, "cabinet": 1.5, "shelf": 1, "sink": 0.8, "garbage_bin": 1,
               "recycle_bin": 0.7, "lamp": 0.7, "painting": 1, "picture": 1, "box": 0.5, "dresser": 0.5},
}
THEME_WEIGHTS: dict[str, float] = {"bedroom": 1.2, "office": 1.3, "living": 1.2, "bathroom": 0.6, "classroom": 0.8,
                                   "dining": 0.9}
#: Categories placed with their back against a wall (else: free-standing on the floor).
AGAINST_WALL = {"bed", "dresser", "bookshelf", "shelf", "cabinet", "toilet", "night_stand", "drawer", "sofa", "sink"}
#: Share of those placed against a wall (the rest stand free, anywhere in the view).
AGAINST_WALL_PROB = 0.9
#: Categories hung on walls.
ON_WALL = {"picture", "painting", "whiteboard"}
#: Small objects that may stand on top of furniture, and the furniture that may carry them.
ON_FURNITURE: dict[str, tuple[str, ...]] = {
    "desk": ("monitor", "keyboard", "computer", "lamp", "paper", "box"),
    "table": ("paper", "computer", "box", "lamp", "monitor"),
    "coffee_table": ("paper", "box"),
    "endtable": ("lamp", "paper", "box"),
    "night_stand": ("lamp", "box", "paper"),
    "dresser": ("lamp", "box", "monitor", "paper"),
    "cabinet": ("box", "lamp", "monitor", "paper", "sink", "computer"),
    "drawer": ("lamp", "box", "paper"),
    "shelf": ("box", "lamp", "paper"),
    "bookshelf": ("box",),
    "bed": ("pillow", "pillow", "paper"),
    "sofa": ("pillow", "pillow"),
    "sofa_chair": ("pillow",),
}
#: Chance that each of ON_FURNITURE's objects is put on its carrier (default 0.5): fewer cushions on
#: sofas and armchairs (most real ones show their own seat and back), a lamp on most night stands.
ON_FURNITURE_PROB: dict[tuple[str, str], float] = {("sofa", "pillow"): 0.25, ("sofa_chair", "pillow"): 0.2,
                                                   ("night_stand", "lamp"): 0.75}
#: Chairs at tables and desks: the gap to the table's edge (m) and the spread of their turn (rad, normal) —
#: pulled out and askew as people leave them, not all lined up against the edge.
CHAIR_PULLED_OUT = ((0.05, 0.4), 0.25)
#: Screens (monitors, laptops) whose front is turned towards the camera side of the room this often:
#: a free-standing desk turned so that its front (its chair, its screen) faces the camera, a screen on
#: other furniture turned round. In real photos screens are mostly seen from the front.
SCREENS = ("monitor", "computer")
SCREEN_FACES_CAMERA = 0.75
#: Free-standing (not wall-backed) objects turned round, with these chances, when their front would face
#: away from the camera: desks (see SCREEN_FACES_CAMERA), storage, whose back in a real room is against a
#: wall or out of view, and armchairs, which face into the room.
FACES_ROOM: dict[str, float] = {"desk": SCREEN_FACES_CAMERA, "sofa_chair": 0.6} | dict.fromkeys(
    ("dresser", "bookshelf", "shelf", "cabinet", "night_stand", "drawer"), 0.75)
#: Furniture put down to carry a table lamp or a counter basin drawn as a primary object.
CARRIERS: dict[str, tuple[str, ...]] = {"lamp": ("night_stand", "endtable", "dresser"), "sink": ("cabinet",)}
#: place_primary's answer for a small object that needs something to stand on.
NEEDS_CARRIER = -2
#: At most this many primary objects of these classes per scene (one room rarely has four toilets).
MAX_PER_SCENE: dict[str, int] = {"toilet": 2, "sink": 2, "bed": 2, "sofa": 2, "whiteboard": 2, "dresser": 2,
                                 "bookshelf": 3, "coffee_table": 2}
#: Tries per object before giving up on it.
TRIES = 25


def faces_camera(x: float, z: float, yaw: float) -> bool:
    """Whether an object at L's (x, z) turned by ``yaw`` has its front (−z in its frame) towards the camera.

    Its front direction in L is ``R_y(yaw) (0, 0, −1) = (−sin yaw, −cos yaw)``; the camera is at the origin.
    """
    return math.sin(yaw) * x + math.cos(yaw) * z > 0.0


class Composer:
    """Places the objects of one scene (see the module docstring)."""

    def __init__(self, rng: np.random.Generator, camera: Camera, room: Room, config: SynthConfig) -> None:
        self.rng, self.config = rng, config
        self.layout = Layout(room, camera)
        self.target = int(rng.integers(config.num_objects[0], config.num_objects[1] + 1))

    @property
    def full(self) -> bool:
        return sum(o.annotate for o in self.layout.objects) >= self.target

    def compose(self) -> list[Placed]:
        """Fill the room; returns the placed objects (supports before what they carry)."""
        r = self.rng
        if r.random() < self.config.mixed_room_prob:
            weights = {c: 1.0 for c in CLASSES if c not in {"monitor", "keyboard", "computer", "paper", "pillow"}}
        else:
            names = list(THEME_WEIGHTS)
            p = np.array([THEME_WEIGHTS[n] for n in names])
            weights = THEMES[names[int(r.choice(len(names), p=p / p.sum()))]]
        cats = list(weights)
        p = np.array([weights[c] for c in cats], dtype=np.float64)
        self.place_fixtures()
        failures = 0
        while not self.full and failures < 8:
            cat = cats[int(r.choice(len(cats), p=p / p.sum()))]
            if sum(o.category == cat for o in self.layout.objects) >= MAX_PER_SCENE.get(cat, 1000):
                failures += 1
                continue
            if self.place_group(cat) < 0:
                failures += 1
        return self.layout.objects

    def place_fixtures(self) -> None:
        """Doors and windows on the walls (rendered, never annotated)."""
        r, lay = self.rng, self.layout
        room = lay.room
        for _ in range(int(r.integers(NUM_FIXTURES[0], NUM_FIXTURES[1] + 1))):
            is_door = r.random() < 0.4
            model = door(r) if is_door else window(r)
            bottom = None
            if not is_door:
                hi = room.floor - room.ceiling - model.extents[1] - 0.2
                if hi < 0.7:
                    continue
                bottom = r.uniform(0.7, min(1.1, hi))
            for _ in range(5):
                wall, along = lay.wall_point_in_view(r)
                p = lay.against_wall(model, wall, along + r.normal(0, 0.5), bottom)
                p.annotate = False
                if lay.try_add(p) >= 0:
                    break

    # --- groups ---------------------------------------------------------------------
    def place_group(self, cat: str) -> int:
        """Place one primary object of ``cat`` and its dependents; its index or −1."""
        r = self.rng
        idx = self.place_primary(cat)
        if idx == NEEDS_CARRIER:
            return self.place_carried(cat)
        if idx < 0:
            return -1
        if cat == "desk":
            self.place_relative("chair", idx, side=-1, face=0.0, prob=0.8)
            if r.random() < 0.6:
                m = self.place_on("monitor", idx, u=r.uniform(0.2, 0.8), w=r.uniform(0.7, 1.0),
                                  rel_yaw=r.normal(0, 0.1))
                if m >= 0:
                    self.place_on("keyboard", idx, u=r.uniform(0.3, 0.7), w=r.uniform(0.0, 0.35),
                                  rel_yaw=r.normal(0, 0.08))
            if r.random() < 0.3:
                self.place_relative("cpu", idx, side=0, face=0.0, prob=1.0)
        elif cat == "table":
            for side in r.permutation(4)[: int(r.integers(1, 5))]:
                self.place_relative("chair", idx, side=int(side) - 1 if side < 3 else 2, face=0.0, prob=0.85)
        elif cat == "bed":
            for s in (-1, 1):
                self.place_relative("night_stand", idx, side=3 * s, face=0.0, prob=0.45)
        elif cat == "sofa":
            self.place_relative("coffee_table", idx, side=-1, face=0.0, prob=0.5)
            self.place_relative("endtable", idx, side=3 * (1 if r.random() < 0.5 else -1), face=0.0, prob=0.35)
        for child in ON_FURNITURE.get(cat, ()):
            if r.random() < ON_FURNITURE_PROB.get((cat, child), 0.5) and not self.full:
                self.place_on(child, idx, u=r.random(), w=r.random(), rel_yaw=r.normal(0, 0.15))
        return idx

    def place_primary(self, cat: str) -> int:
        """A floor, wall-backed or wall-hung object somewhere in the view."""
        r, lay = self.rng, self.layout
        room, cam = lay.room, lay.camera
        model = build_object(cat, r)
        if cat in CARRIERS and model.extents[1] < 0.5:  # table lamp / counter basin
            return NEEDS_CARRIER
        for _ in range(TRIES):
            if cat in ON_WALL or (cat in AGAINST_WALL and r.random() < AGAINST_WALL_PROB):
                wall, along = lay.wall_point_in_view(r)
                along += r.normal(0, 0.3)
                bottom = None
                if cat in ON_WALL:
                    lo = 0.75 if cat == "whiteboard" else 0.9
                    hi = min(1.7, room.floor - room.ceiling - model.extents[1] - 0.15)
                    if hi < lo:
                        return -1
                    bottom = r.uniform(lo, hi)
                p = lay.against_wall(model, wall, along, bottom)
            else:
                half_fov = math.atan2(cam.width / 2, cam.K[0, 0])
                a = r.uniform(-half_fov, half_fov) * 0.95
                dist = 1.0 + 4.5 * r.beta(1.8, 2.6)
                if r.random() < 0.5:
                    yaw = room.yaw + r.integers(4) * math.pi / 2 + r.normal(0, 0.08)
                else:
                    yaw = r.uniform(-math.pi, math.pi)
                x, z = dist * math.sin(a), dist * math.cos(a)
                if cat in FACES_ROOM and not faces_camera(x, z, yaw) and r.random() < FACES_ROOM[cat]:
                    yaw += math.pi  # a desk's screens and chair side, a cabinet's doors, an armchair's seat
                p = lay.on_floor(model, x, z, float(yaw))
            idx = lay.try_add(p)
            if idx >= 0:
                return idx
        return -1

    def place_carried(self, cat: str) -> int:
        """A table lamp or a basin on existing furniture that can carry it, or on new furniture."""
        r, lay = self.rng, self.layout
        carriers = CARRIERS[cat]
        found = [i for i, o in enumerate(lay.objects) if o.category in carriers or
                 (cat == "lamp" and o.category in ("desk", "table", "cabinet", "shelf"))]
        if found and r.random() < 0.6:
            parent = found[int(r.integers(len(found)))]
        else:
            parent = self.place_primary(carriers[int(r.integers(len(carriers)))])
            if parent < 0:
                return -1
        return self.place_on(cat, parent, u=r.random(), w=r.uniform(0.3, 0.7), rel_yaw=r.normal(0, 0.1))

    def place_relative(self, cat: str, anchor: int, *, side: int, face: float, prob: float) -> int:
        """Put ``cat`` on the floor next to ``anchor``.

        ``side``: −1 in front (−z), 1 behind, 0 / 2 to the right / left (±x) — the
        object's front turned towards the anchor —, or ±3 beside the anchor's back end,
        facing its way (night stands next to a headboard). ``face`` is added to that yaw.
        """
        r, lay = self.rng, self.layout
        if r.random() > prob or self.full:
            return -1
        a = lay.objects[anchor]
        model = build_object(cat, r)
        W, _, D = a.model.extents
        w, _, d = model.extents
        gaps, turn = CHAIR_PULLED_OUT if cat == "chair" else ((0.02, 0.25), 0.1)
        for _ in range(TRIES // 3):
            gap = r.uniform(*gaps)
            if side == -1:
                q, yaw = (r.uniform(-W / 3, W / 3), 0.0, -(D / 2 + d / 2 + gap)), math.pi
            elif side == 1:
                q, yaw = (r.uniform(-W / 3, W / 3), 0.0, D / 2 + d / 2 + gap), 0.0
            elif side in (0, 2):
                s = 1 if side == 0 else -1
                q, yaw = (s * (W / 2 + d / 2 + gap), 0.0, r.uniform(-D / 4, D / 4)), s * math.pi / 2
            else:
                s = 1 if side > 0 else -1
                q, yaw = (s * (W / 2 + w / 2 + gap), 0.0, D / 2 - d / 2), 0.0
            if cat == "cpu":
                q, yaw = (r.choice([-1, 1]) * (W / 2 + w / 2 + gap), 0.0, r.uniform(-D / 4, D / 4)), 0.0
            x, _, z = a.to_level(np.asarray(q, dtype=np.float64))
            p = lay.on_floor(model, float(x), float(z), float(a.yaw + yaw + face + r.normal(0, turn)))
            idx = lay.try_add(p)
            if idx >= 0:
                return idx
        return -1

    def place_on(self, cat: str, parent: int, *, u: float, w: float, rel_yaw: float) -> int:
        """Put ``cat`` on the support surface of ``parent`` near relative position (u, w)."""
        r, lay = self.rng, self.layout
        if self.full:
            return -1
        model = build_object(cat, r)
        if cat in ("lamp", "sink") and model.extents[1] > 1.0:
            return -1
        sup = lay.objects[parent]
        if cat in SCREENS and sup.category != "desk":  # a desk's screens face its chair (the desk is turned)
            cx, cz = sup.to_level(np.zeros(3))[[0, 2]]
            if not faces_camera(float(cx), float(cz), sup.yaw + rel_yaw) and r.random() < SCREEN_FACES_CAMERA:
                rel_yaw += math.pi
        for k in range(TRIES // 3):
            p = lay.on_top(model, parent, u if k == 0 else r.random(), w if k == 0 else r.random(), rel_yaw)
            if p is None:
                return -1
            idx = lay.try_add(p, need_view=False)
            if idx >= 0:
                return idx
        return -1

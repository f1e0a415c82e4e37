"""SynthRooms as real rooms are photographed: screens seen from the front, night stands' open shelves."""
from __future__ import annotations

import numpy as np

from perspectivenet_core.data.synth.camera import sample_camera
from perspectivenet_core.data.synth.config import SynthConfig
from perspectivenet_core.data.synth.layout import SCREENS, Composer, faces_camera
from perspectivenet_core.data.synth.models import build_object, sample_extents
from perspectivenet_core.data.synth.room import sample_room

#: Share of screens that must face the camera (0.70 before they were turned).
MIN_SCREENS_FACING = 0.85
#: Share of night stands with an open shelf a ray from the front sees into (0 when it was inside the carcass).
MIN_OPEN_SHELVES = 0.4


def test_faces_camera_reads_the_front_direction():
    # Front is −z in the object frame: at yaw 0 it points at the camera from z > 0, away from it at z < 0.
    assert faces_camera(0.0, 3.0, 0.0) and not faces_camera(0.0, -3.0, 0.0)
    assert faces_camera(0.0, 3.0, 0.4) and not faces_camera(0.0, 3.0, np.pi)
    assert faces_camera(2.0, 0.0, np.pi / 2) and not faces_camera(2.0, 0.0, -np.pi / 2)


def test_screens_mostly_face_the_camera():
    facing = []
    for seed in range(3_100_000, 3_100_060):
        rng = np.random.Generator(np.random.PCG64(seed))
        config = SynthConfig()
        camera = sample_camera(rng, config)
        room = sample_room(rng, camera)
        for o in Composer(rng, camera, room, config).compose():
            if o.category in SCREENS:
                facing.append(faces_camera(float(o.centre[0]), float(o.centre[2]), o.yaw))
    assert len(facing) >= 20, f"only {len(facing)} screens in 60 layouts"
    assert np.mean(facing) >= MIN_SCREENS_FACING, f"{np.mean(facing):.2f} of {len(facing)} screens face the camera"


def _sees_into(model) -> bool:
    """Whether a ray along +z at x = 0 passes the middle of the depth somewhere in the lower 60 %.

    Only above a height where the ray is blocked: not the space between the legs.
    """
    lo = model.parts[:, :3] - model.parts[:, 3:] / 2
    hi = model.parts[:, :3] + model.parts[:, 3:] / 2
    H = model.extents[1]
    blocked = False
    for y in np.arange(H / 2 - 0.005, H / 2 - 0.6 * H, -0.005):  # y down: upwards from the floor, y = H/2
        on_ray = (lo[:, 0] <= 0.0) & (hi[:, 0] >= 0.0) & (lo[:, 1] <= y) & (hi[:, 1] >= y)
        passes = not on_ray.any() or lo[on_ray, 2].min() > 0.0
        if passes and blocked:
            return True
        blocked |= not passes
    return False


def test_night_stands_show_open_shelves():
    rng = np.random.Generator(np.random.PCG64(5))
    models = [build_object("night_stand", rng, sample_extents("night_stand", rng)) for _ in range(60)]
    share = np.mean([_sees_into(m) for m in models])
    assert share >= MIN_OPEN_SHELVES, f"{share:.2f} of night stands show an open shelf"

"""One SynthRooms scene from one seed, and many scenes in parallel.

Convention: scene ``seed`` uses ``np.random.Generator(PCG64(seed))`` and nothing
else, so a scene depends only on its seed and the config (not on worker count or
order); :func:`generate` gives scene ``i`` the seed ``seed + i`` and
``image_id = seed + i``. Object ids are assigned by :func:`generate` in order
(0, 1, 2, … over the whole run); :func:`generate_scene` leaves them at −1.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from functools import partial
from typing import Iterator

import numpy as np

from ..records import ImageRecord
from .annotate import annotate, kept_objects
from .camera import Camera, sample_camera
from .clutter import ceiling_light
from .config import SynthConfig
from .layout import Composer
from .placement import Placed, Room
from .render import PartTable, Raycast, cast
from .room import sample_look, sample_room
from .lights import Lights, white_balance
from .shade import auto_exposure, shade, to_uint8

#: Blur sigmas in the config are for this image width; scaled to the output width.
REFERENCE_WIDTH = 640


@dataclass
class Scene:
    """A generated scene with its internals (parts, placement), for tests and debugging."""

    record: ImageRecord
    camera: Camera
    room: Room
    objects: list[Placed]  # everything placed, in placement order
    kept: list[int]  # objects[kept[i]] is record.objects[i]
    raycast: Raycast


def build_scene(seed: int, config: SynthConfig | None = None) -> Scene:
    """Generate the scene of ``seed`` and keep its internals (see :func:`generate_scene`)."""
    config = config or SynthConfig()
    if seed < 0:
        raise ValueError(f"seed must be >= 0; got {seed}")
    rng = np.random.Generator(np.random.PCG64(seed))
    camera = sample_camera(rng, config)
    room = sample_room(rng, camera)
    objects = Composer(rng, camera, room, config).compose()
    look = sample_look(rng)
    lights = Lights.sample(rng, room, objects)
    fixture = ceiling_light(rng)  # rendered, not annotated; last, so annotation indices are unchanged
    y = room.ceiling + fixture.extents[1] / 2
    objects = [*objects, Placed(fixture, np.array([lights.lamp_pos[0, 0], y, lights.lamp_pos[0, 2]], dtype=np.float64),
                                room.yaw, annotate=False)]
    d = camera.ray_directions()
    table = PartTable.from_objects(objects)
    ray = cast(camera, room, table, len(objects), d)
    rgb = shade(ray, d, table, objects, room, look, lights)
    blur = 0.0
    if rng.random() < config.blur_prob:
        blur = rng.uniform(*config.blur_sigma) * camera.width / REFERENCE_WIDTH
    exposure = auto_exposure(rgb, float(rng.uniform(*config.exposure_key)), config.exposure_gain)
    wb = white_balance(lights, rng, config.white_balance, config.white_balance_error)
    noise = float(rng.uniform(*config.noise_std))
    quality = int(rng.integers(config.jpeg_quality[0], config.jpeg_quality[1] + 1))
    jpeg = rng.random() < config.jpeg_prob
    image = to_uint8(rgb, rng, exposure=exposure, noise_std=noise, blur_sigma=blur, white_balance=wb,
                     jpeg_quality=quality if jpeg else None)
    records, mask = annotate(camera, objects, table, ray, config)
    kept = kept_objects(objects, ray)
    record = ImageRecord(
        image_id=int(seed), width=camera.width, height=camera.height, K=camera.K.copy(), pitch=float(camera.pitch),
        roll=float(camera.roll), objects=records, image=image, depth=ray.depth.astype(np.float32),
        instance_mask=mask.astype(np.int32),
    )
    return Scene(record, camera, room, objects, kept, ray)


def generate_scene(seed: int, config: SynthConfig | None = None) -> ImageRecord:
    """The SynthRooms scene of ``seed``: image, depth, instance mask and object annotations.

    Returns:
        ImageRecord with ``image`` (H, W, 3) uint8, ``depth`` (H, W) float32 metres
        along z, ``instance_mask`` (H, W) int32 and ``image_id = seed``.
    """
    return build_scene(seed, config).record


def _init_worker() -> None:
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover - torch is a project dependency
        pass


def generate(n: int, seed: int, config: SynthConfig | None = None, workers: int | None = None
             ) -> Iterator[ImageRecord]:
    """Scenes ``seed, seed + 1, …, seed + n − 1`` in order, on ``workers`` processes.

    ``workers`` None uses ``os.cpu_count()``; 1 runs in this process. Object ids are
    numbered 0, 1, … across the run, in scene order.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0; got {n}")
    config = config or SynthConfig()
    workers = os.cpu_count() or 1 if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be >= 1; got {workers}")
    seeds = range(seed, seed + n)
    next_id = 0
    if workers == 1 or n <= 1:
        scenes = (generate_scene(s, config) for s in seeds)
        for rec in scenes:
            for o in rec.objects:
                o.object_id, next_id = next_id, next_id + 1
            yield rec
        return
    import multiprocessing as mp

    with mp.get_context("fork").Pool(workers, initializer=_init_worker) as pool:
        for rec in pool.imap(partial(generate_scene, config=config), seeds,
                             chunksize=max(1, min(8, n // (4 * workers)))):
            for o in rec.objects:
                o.object_id, next_id = next_id, next_id + 1
            yield rec

"""SynthRooms: seeds → identical bytes, parts → tight boxes, parallel generation = sequential."""
from __future__ import annotations

import numpy as np
import pytest

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.data.synth import SynthConfig, build_scene, generate, generate_scene
from perspectivenet_core.data.synth.models import build_object

SMALL = SynthConfig(size=(160, 120))


def _bytes(rec) -> bytes:
    """Every pixel and annotation of a record as bytes."""
    chunks = [rec.image.tobytes(), rec.depth.tobytes(), rec.instance_mask.tobytes(), rec.K.tobytes(),
              np.array([rec.pitch, rec.roll, rec.width, rec.height]).tobytes()]
    for o in rec.objects:
        chunks += [o.category.encode(), o.box2d.tobytes(), o.box3d.tobytes(), o.points.tobytes(),
                   np.array([o.visibility, o.truncation, o.ignore]).tobytes()]
    return b"".join(chunks)


def test_same_seed_same_bytes_and_different_seeds_differ():
    a, b = generate_scene(42, SMALL), generate_scene(42, SMALL)
    assert _bytes(a) == _bytes(b)
    c = generate_scene(43, SMALL)
    assert not np.array_equal(a.image, c.image)
    assert _bytes(a) != _bytes(c)


def test_parallel_generation_equals_sequential_and_numbers_objects():
    seq = list(generate(6, 100, SMALL, workers=1))
    par = list(generate(6, 100, SMALL, workers=2))
    assert [r.image_id for r in seq] == list(range(100, 106))
    assert [_bytes(r) for r in seq] == [_bytes(r) for r in par]
    ids = [o.object_id for r in par for o in r.objects]
    assert ids == list(range(len(ids)))
    # Scene i of a run is the scene of seed S + i on its own.
    assert _bytes(seq[3]) == _bytes(generate_scene(103, SMALL))


@pytest.mark.parametrize("category", CLASSES)
def test_objects_have_parts_and_their_box_is_the_tight_hull(category):
    rng = np.random.Generator(np.random.PCG64(5))
    for _ in range(5):
        m = build_object(category, rng)
        assert len(m.parts) >= 2, f"{category} has a single part"
        lo = (m.parts[:, :3] - m.parts[:, 3:] / 2).min(0)
        hi = (m.parts[:, :3] + m.parts[:, 3:] / 2).max(0)
        np.testing.assert_allclose(hi - lo, m.extents, atol=1e-12)
        np.testing.assert_allclose((hi + lo) / 2, 0.0, atol=1e-12)
        assert (m.parts[:, 3:] > 0).all()


def test_scene_boxes_are_the_tight_hull_of_their_parts_in_level_frame():
    scene = build_scene(11, SMALL)
    for i, obj in zip(scene.kept, scene.record.objects):
        placed = scene.objects[i]
        c, s = np.cos(placed.yaw), np.sin(placed.yaw)
        R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        corners = (placed.model.parts[:, None, :3] + signs[None] * placed.model.parts[:, None, 3:] / 2).reshape(-1, 3)
        in_l = placed.centre + corners @ R.T
        local = (in_l - obj.box3d[:3]) @ R  # back into the object box's frame
        np.testing.assert_allclose(local.max(0), obj.box3d[3:6] / 2, atol=1e-9)
        np.testing.assert_allclose(local.min(0), -obj.box3d[3:6] / 2, atol=1e-9)
        assert obj.box3d[6] == placed.yaw


def test_bad_config_and_seed_raise_clear_errors():
    with pytest.raises(ValueError, match="size"):
        SynthConfig(size=(8, 8))
    with pytest.raises(ValueError, match="num_objects"):
        SynthConfig(num_objects=(5, 2))
    with pytest.raises(ValueError, match="seed"):
        generate_scene(-1, SMALL)
    with pytest.raises(ValueError, match="workers"):
        list(generate(2, 0, SMALL, workers=0))

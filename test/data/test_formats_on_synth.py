"""The formats over real SynthRooms output: JSON and bag round trips, Dataset consistency."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from perspectivenet_core.data.bag import read_bag, write_bag
from perspectivenet_core.data.dataset import SceneDataset
from perspectivenet_core.data.omni3d_json import read_dataset, write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate
from perspectivenet_core.geometry import perspective_points, wrap_angle


@pytest.fixture(scope="module")
def scenes():
    return list(generate(3, 11, SynthConfig(size=(96, 72)), workers=1))


def test_synth_scenes_survive_json_and_bag(tmp_path, scenes):
    assert sum(len(r.objects) for r in scenes) > 0
    back = read_dataset(write_dataset(tmp_path / "json", scenes), load_maps=True)
    bag = list(read_bag(write_bag(tmp_path / "bag", scenes)))
    for a, b, c in zip(scenes, back, bag):
        np.testing.assert_array_equal(b.load_image(tmp_path / "json"), a.image)
        np.testing.assert_array_equal(b.depth, a.depth)
        np.testing.assert_array_equal(b.instance_mask, a.instance_mask)
        np.testing.assert_array_equal(c.image, a.image)
        for rec in (b, c):
            np.testing.assert_allclose(rec.K, a.K, atol=1e-9)
            assert rec.pitch == pytest.approx(a.pitch, abs=1e-9) and rec.roll == pytest.approx(a.roll, abs=1e-9)
            assert [o.category for o in rec.objects] == [o.category for o in a.objects]
            for oa, ob in zip(a.objects, rec.objects):
                np.testing.assert_allclose(ob.box3d[:6], oa.box3d[:6], atol=1e-9)
                # a bag carries an orientation, so its yaw comes back wrapped to (−π, π]
                assert float(wrap_angle(np.array([ob.box3d[6] - oa.box3d[6]]))[0]) == pytest.approx(0, abs=1e-9)
                np.testing.assert_allclose(ob.points, oa.points, atol=1e-6)
        for oa, ob in zip(a.objects, b.objects):
            np.testing.assert_allclose(ob.box2d, oa.box2d, atol=1e-9)
            assert (ob.ignore, ob.visibility, ob.truncation) == (oa.ignore, oa.visibility, oa.truncation)


def test_synth_points_stay_projections_through_the_dataset(scenes):
    ds = SceneDataset(scenes, short_side=48, flip_prob=1.0)
    for i in range(len(ds)):
        _, t = ds[i]
        want = perspective_points(t["boxes3d"].double(), t["K"].double(), t["pitch"].double(), t["roll"].double())
        torch.testing.assert_close(t["points"].double(), want, atol=2e-3, rtol=0)

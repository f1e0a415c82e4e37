"""SceneDataset: target contract, 3D-consistent flip and resize, determinism, jitter, helpers."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from perspectivenet_core.categories import CLASS_TO_ID, typical_extents
from perspectivenet_core.data.dataset import SceneDataset, class_mean_sizes, collate
from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.geometry import perspective_points

KEYS = {"boxes": ((-1, 4), torch.float32), "labels": ((-1,), torch.int64), "boxes3d": ((-1, 7), torch.float32),
        "points": ((-1, 9, 2), torch.float32), "K": ((3, 3), torch.float32), "pitch": ((), torch.float32),
        "roll": ((), torch.float32), "ignore": ((-1,), torch.bool), "visibility": ((-1,), torch.float32),
        "image_id": ((), torch.int64)}
PX = 2e-3  # float32 pixels


def check_target(image, target, n, h, w):
    assert image.dtype == torch.float32 and image.shape == (3, h, w)
    assert 0.0 <= float(image.min()) and float(image.max()) <= 1.0
    assert set(target) == set(KEYS)
    for key, (shape, dtype) in KEYS.items():
        want = tuple(n if s == -1 else s for s in shape)
        assert target[key].dtype == dtype and tuple(target[key].shape) == want, key


def reprojected(target):
    return perspective_points(target["boxes3d"].double(), target["K"].double(), target["pitch"].double(),
                              target["roll"].double())


def test_targets_follow_the_contract(make_record):
    rec = make_record(1, 4)
    image, target = SceneDataset([rec])[0]
    check_target(image, target, 4, 48, 64)
    np.testing.assert_array_equal((image * 255).round().byte().permute(1, 2, 0).numpy(), rec.image)
    assert target["labels"].tolist() == [CLASS_TO_ID[o.category] + 1 for o in rec.objects]
    assert target["ignore"].tolist() == [o.ignore for o in rec.objects]
    assert int(target["image_id"]) == 1
    torch.testing.assert_close(target["points"].double(), reprojected(target), atol=PX, rtol=0)


def test_zero_object_image(make_record):
    for kwargs in ({}, {"flip_prob": 1.0, "short_side": 24, "box_jitter": 0.2}):
        image, target = SceneDataset([make_record(2, 0)], **kwargs)[0]
        h, w = (24, 32) if kwargs else (48, 64)
        check_target(image, target, 0, h, w)


def test_flip_is_3d_consistent(make_record):
    rec = make_record(3, 5)
    plain = SceneDataset([rec])[0]
    image, target = SceneDataset([rec], flip_prob=1.0)[0]
    check_target(image, target, 5, 48, 64)
    torch.testing.assert_close(image, plain[0].flip(-1))
    torch.testing.assert_close(target["points"].double(), reprojected(target), atol=PX, rtol=0)
    assert float(target["roll"]) == pytest.approx(-rec.roll) and float(target["pitch"]) == pytest.approx(rec.pitch)
    boxes, orig = target["boxes"], plain[1]["boxes"]
    torch.testing.assert_close(boxes[:, [0, 2]], 63 - orig[:, [2, 0]])
    torch.testing.assert_close(target["boxes3d"][:, 3:6], plain[1]["boxes3d"][:, 3:6])  # sizes unchanged


@pytest.mark.parametrize("short_side, size", [(24, (24, 32)), (100, (100, 133))])
def test_resize_scales_k_boxes_and_points(make_record, short_side, size):
    rec = make_record(4, 3)
    plain = SceneDataset([rec])[0][1]
    for flip in (0.0, 1.0):
        image, target = SceneDataset([rec], short_side=short_side, flip_prob=flip)[0]
        check_target(image, target, 3, *size)
        torch.testing.assert_close(target["points"].double(), reprojected(target), atol=PX, rtol=0)
    _, target = SceneDataset([rec], short_side=short_side)[0]
    sx, sy = size[1] / 64, size[0] / 48
    expect = torch.stack([sx * (plain["boxes"][:, 0::2] + 0.5) - 0.5, sy * (plain["boxes"][:, 1::2] + 0.5) - 0.5], -1)
    torch.testing.assert_close(target["boxes"][:, [0, 2]], expect[..., 0])
    torch.testing.assert_close(target["boxes"][:, [1, 3]], expect[..., 1])
    torch.testing.assert_close(target["boxes3d"], plain["boxes3d"])  # 3D is unaffected by resizing


def test_random_draws_depend_on_seed_epoch_index(make_record):
    records = [make_record(i, 2) for i in range(12)]
    ds = SceneDataset(records, flip_prob=0.5, seed=7, box_jitter=0.1)
    first = [ds[i][1] for i in range(12)]
    again = SceneDataset(records, flip_prob=0.5, seed=7, box_jitter=0.1)
    for i in range(12):
        torch.testing.assert_close(again[i][1]["boxes"], first[i]["boxes"])
        assert float(again[i][1]["roll"]) == float(first[i]["roll"])
    flips0 = [abs(float(t["roll"]) - records[i].roll) > 1e-6 for i, t in enumerate(first)]
    assert 0 < sum(flips0) < 12
    ds.set_epoch(1)
    flips1 = [abs(float(ds[i][1]["roll"]) - records[i].roll) > 1e-6 for i in range(12)]
    assert flips1 != flips0


def test_box_jitter_moves_boxes_within_bounds(make_record):
    rec = make_record(5, 6)
    plain = SceneDataset([rec])[0][1]["boxes"]
    _, target = SceneDataset([rec], box_jitter=0.1)[0]
    boxes = target["boxes"]
    assert not torch.allclose(boxes, plain)
    wh = (plain[:, 2:] - plain[:, :2]).repeat(1, 2)
    assert bool(((boxes - plain).abs() <= 0.1 * wh + 1e-4).all())
    assert bool((boxes[:, 2:] > boxes[:, :2]).all()) and float(boxes.min()) >= -0.5
    torch.testing.assert_close(target["points"], SceneDataset([rec])[0][1]["points"])  # points untouched


def test_from_json_collate_and_loader(tmp_path, make_record):
    records = [make_record(6, 2), make_record(7, 0), make_record(8, 3)]
    json_path = write_dataset(tmp_path, records)
    ds = SceneDataset(json_path, short_side=24)
    loader = torch.utils.data.DataLoader(ds, batch_size=2, collate_fn=collate)
    batches = list(loader)
    assert [len(images) for images, _ in batches] == [2, 1]
    images, targets = batches[0]
    assert images[0].shape == (3, 24, 32) and targets[1]["boxes"].shape == (0, 4)
    np.testing.assert_array_equal(SceneDataset(json_path)[0][0].numpy(), SceneDataset(records)[0][0].numpy())
    assert collate([]) == ([], [])


def test_class_mean_sizes(make_record):
    a, b = make_record(9, 2), make_record(10, 1)
    a.objects[0].category = a.objects[1].category = b.objects[0].category = "chair"
    b.objects[0].ignore = True
    a.objects[0].ignore = a.objects[1].ignore = False
    means = class_mean_sizes([a, b])
    assert means.shape == (30, 3)
    np.testing.assert_allclose(means[CLASS_TO_ID["chair"]], (a.objects[0].box3d[3:6] + a.objects[1].box3d[3:6]) / 2)
    np.testing.assert_allclose(means[CLASS_TO_ID["bed"]], typical_extents()[CLASS_TO_ID["bed"]])


def test_bad_arguments_and_records(make_record):
    rec = make_record(11, 1)
    with pytest.raises(ValueError, match="flip_prob"):
        SceneDataset([rec], flip_prob=2)
    with pytest.raises(ValueError, match="short_side"):
        SceneDataset([rec], short_side=0)
    rec.objects[0].category = "spaceship"
    with pytest.raises(ValueError, match="image 11, object 0: unknown category 'spaceship'"):
        SceneDataset([rec])


def test_photometric_randomisation_changes_pixels_only_and_repeats(make_record):
    recs = [make_record(s, 3) for s in range(4)]
    plain = SceneDataset(recs, flip_prob=0.5, seed=3)
    aug = SceneDataset(recs, flip_prob=0.5, seed=3, photometric=1.0)
    changed = 0
    for i in range(len(recs)):
        (a, ta), (b, tb), (b2, _) = plain[i], aug[i], aug[i]
        torch.testing.assert_close(b, b2)  # the draw follows (seed, epoch, index)
        for key in ta:
            torch.testing.assert_close(ta[key], tb[key])  # annotations untouched (flip draws unchanged)
        changed += int(not torch.equal(a, b))
        assert b.dtype == torch.float32 and 0.0 <= float(b.min()) and float(b.max()) <= 1.0
    assert changed >= 3
    aug.set_epoch(1)
    assert any(not torch.equal(aug[i][0], b) for i in range(len(recs)) for b in [SceneDataset(
        recs, flip_prob=0.5, seed=3, photometric=1.0)[i][0]])
    with pytest.raises(ValueError, match="photometric must be a probability"):
        SceneDataset(recs, photometric=1.5)


def test_template_centres_are_per_class_modes_of_the_gt_point_sets(make_record):
    from perspectivenet_core.data.dataset import template_centres
    from perspectivenet_core.geometry import FLIP_POINT_ORDER, normalize_points

    recs = [make_record(s, 6) for s in range(12)]
    centres = template_centres(recs, 3, (-0.5, 1.5))
    assert centres.shape == (30, 3, 9, 2) and np.isfinite(centres).all()
    assert centres.min() >= -0.5 and centres.max() <= 1.5
    # K = 1: the centre is the mean of the class's sets and their mirror images (the flip augmentation)
    one = template_centres(recs, 1, (-0.5, 1.5))
    kept = [o for r in recs for o in r.objects if not o.ignore]
    o = max(kept, key=lambda x: sum(y.category == x.category for y in kept))  # the class with most objects
    sets = [np.clip(normalize_points(np.asarray(x.points)[None], np.asarray(x.box2d)[None])[0], -0.5, 1.5)
            for r in recs for x in r.objects if x.category == o.category and not x.ignore]
    mirrored = [np.stack([1.0 - p[:, 0], p[:, 1]], -1)[list(FLIP_POINT_ORDER)] for p in sets]
    np.testing.assert_allclose(one[CLASS_TO_ID[o.category], 0], np.mean(sets + mirrored, 0), atol=1e-5)
    # K = 3 spreads out: three different centres for a class with enough objects
    c = centres[CLASS_TO_ID[o.category]]
    if len(sets) >= 3:
        assert np.abs(c[0] - c[1]).max() > 1e-3 and np.abs(c[1] - c[2]).max() > 1e-3


def test_templates_start_at_the_data_centres():
    from perspectivenet_core.model.heads import TemplatePredictor

    pred = TemplatePredictor(8, 30, 3, (-0.5, 1.5))
    centres = torch.rand(30, 3, 9, 2) * 1.8 - 0.4
    pred.init_templates(centres)
    with torch.no_grad():
        pred.templates.weight.zero_()
        t, w = pred.mixture(torch.rand(5, 8))
    torch.testing.assert_close(t, centres.expand(5, -1, -1, -1, -1), atol=1e-5, rtol=0)
    assert w.shape == (5, 30, 3)
    with pytest.raises(ValueError, match="template centres must have shape"):
        pred.init_templates(torch.zeros(30, 2, 9, 2))

"""The feature cache: stored maps, equal losses to training from images, refusal of another key.

The stored maps are the trunk's, training from them gives the losses of training from images, and a
cache of another trunk, weights file, image set or input size is refused with the fields that differ.
"""
import dataclasses
import json

import numpy as np
import pytest
import torch

from engine_helpers import frozen_lite_train_config, lite_trunk_file, synth_set
from perspectivenet_core.data.dataset import SceneDataset
from perspectivenet_core.data.omni3d_json import read_dataset
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.feature_cache import META_FILE, FeatureCache, cache_key, ensure_feature_cache
from perspectivenet_core.model import build_model

CPU = torch.device("cpu")
#: float16 keeps 11 significant bits: a relative rounding of at most 2^-11 per stored value.
F16_RTOL = 2.0**-10


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lite_weights")
    return {name: lite_trunk_file(folder / f"{name}.safetensors", seed=seed) for name, seed in (("a", 0), ("b", 1))}


def _dataset(json_path, cfg):
    return SceneDataset(read_dataset(json_path), short_side=cfg.short_side, flip_prob=cfg.flip_prob,
                        box_jitter=cfg.box_jitter, seed=cfg.seed, root=json_path.parent)


def _model(cfg):
    torch.manual_seed(cfg.seed)
    return build_model(cfg.model)


def test_stored_maps_are_the_trunks_of_the_image_and_of_its_mirror(synth_json, weights, tmp_path):
    cfg = frozen_lite_train_config(weights["a"])
    data, model = _dataset(synth_json, cfg), _model(cfg).eval()
    cache = ensure_feature_cache(str(tmp_path / "c"), data, model, cfg.model)
    assert len(cache) == 3 and cache.levels[0].dtype == np.float16
    assert cache.key.input_size == ((128, 171), (128, 171), (128, 192))  # padded to a multiple of 32
    for index in (0, 2):
        stored = {m: cache.features(index, m) for m in (False, True)}
        for mirrored in (False, True):
            image = data.image(index, flip=mirrored).float() / 255
            ref = model.backbone.trunk_features(model.transform([image])[0].tensors)
            assert [tuple(f.shape) for f in stored[mirrored].levels] == [tuple(f.shape) for f in ref]
            for got, want in zip(stored[mirrored].levels, ref):
                torch.testing.assert_close(got.float(), want, rtol=F16_RTOL, atol=1e-4)
        # the mirror's maps are not the image's (nor the image's maps mirrored: padding and strides differ)
        assert (stored[True].levels[0].float() - stored[False].levels[0].float()).abs().max() > 0.1


def test_training_from_the_cache_gives_the_losses_of_training_from_images(synth_json, weights, tmp_path):
    images_cfg = frozen_lite_train_config(weights["a"])
    cached_cfg = dataclasses.replace(images_cfg, feature_cache=str(tmp_path / "cache"))
    trainers = {name: build_trainer(cfg, synth_json, tmp_path / name, device=CPU, progress=False)
                for name, cfg in (("images", images_cfg), ("cached", cached_cfg))}
    assert (tmp_path / "cache" / META_FILE).is_file()
    # The run folder records what the cache cost (tools/cpu_curves.py charges its build CPU time to the run).
    cost = json.loads((tmp_path / "cached" / "feature_cache.json").read_text())
    assert cost["folder"] == str(tmp_path / "cache") and cost["images"] == 3 and cost["size_bytes"] > 0
    assert cost["build_cpu_s"] > 0 and cost["build_s"] > 0
    assert not (tmp_path / "images" / "feature_cache.json").exists()
    # Two steps of batch 2 over the 3 scenes, flipped and unflipped samples among them, as the DataLoader feeds them.
    batches = [[trainers["images"].source[n] for n in (2 * it, 2 * it + 1)] for it in range(2)]
    assert {trainers["images"].source.dataset.target(i)[1] for i in range(3)} == {False, True}
    for it, batch in enumerate(batches):
        a = trainers["images"].step(it, batch)
        b = trainers["cached"].step(it, [trainers["cached"].source[n] for _, _, n in batch])
        assert a["image_ids"] == b["image_ids"]
        keys = sorted(k for k in a if k.startswith("loss"))
        assert keys == sorted(k for k in b if k.startswith("loss"))
        assert ("loss_proj" in keys) == (it >= 1)  # the consistency losses are compared too
        for k in keys:
            # The cache holds float16 maps: measured up to 0.42 % apart (loss_box3d; 0.36 % loss_d1) on these
            # scenes, under AVX2 and the plain kernels alike; a wrong map (the mirror's, another image's)
            # moves them by far more.
            assert b[k] == pytest.approx(a[k], rel=1e-2, abs=1e-5), (it, k)


def test_a_cache_of_another_trunk_weights_image_set_or_size_is_refused(synth_json, weights, tmp_path):
    cfg = frozen_lite_train_config(weights["a"])
    folder = str(tmp_path / "c")
    data = _dataset(synth_json, cfg)
    ensure_feature_cache(folder, data, _model(cfg), cfg.model)
    mtime = (tmp_path / "c" / "level0.npy").stat().st_mtime_ns
    ensure_feature_cache(folder, data, _model(cfg), cfg.model)  # same key: used as it is
    assert (tmp_path / "c" / "level0.npy").stat().st_mtime_ns == mtime

    def refused(model_cfg, dataset, *names):
        with pytest.raises(ValueError, match="built for another configuration") as err:
            ensure_feature_cache(folder, dataset, build_model(model_cfg), model_cfg)
        message = str(err.value)
        for name in names:
            assert f"{name}: the cache has" in message
        assert str(tmp_path / "c") in message
        return message

    message = refused(dataclasses.replace(cfg.model, backbone_weights=weights["b"]), data, "weights_sha256")
    assert "trunk" not in message.split("configuration:")[1].split(";")[0]
    lite1 = lite_trunk_file(tmp_path / "lite1.safetensors", "efficientnet_lite1")
    message = refused(dataclasses.replace(cfg.model, backbone="efficientnet_lite1", backbone_weights=lite1), data,
                      "trunk", "weights_sha256")
    assert "'efficientnet_lite0', this run has 'efficientnet_lite1'" in message
    other = synth_set(tmp_path / "other", seeds=(0, 1, 5))
    refused(cfg.model, _dataset(other, cfg), "image_set")
    refused(dataclasses.replace(cfg.model, min_size=96, max_size=128), data, "input_size")
    halved = SceneDataset(read_dataset(synth_json), short_side=64, root=synth_json.parent)
    refused(cfg.model, halved, "input_size")


def test_auto_folders_follow_the_key_and_an_interrupted_build_resumes(synth_json, weights, tmp_path, monkeypatch):
    monkeypatch.setenv("PN_CACHE", str(tmp_path))
    cfg = frozen_lite_train_config(weights["a"])
    data, model = _dataset(synth_json, cfg), _model(cfg)
    cache = ensure_feature_cache("auto", data, model, cfg.model)
    assert cache.folder.parent == tmp_path / "features" and cache.folder.name.startswith("efficientnet_lite0-")
    other = dataclasses.replace(cfg.model, backbone_weights=weights["b"])
    assert ensure_feature_cache("auto", data, build_model(other), other).folder != cache.folder  # a new key
    # an interrupted build (1 of 3 images done) is finished, not restarted or refused
    reference = cache.features(2, True).levels[1].clone()
    meta = json.loads((cache.folder / META_FILE).read_text())
    (cache.folder / META_FILE).write_text(json.dumps({**meta, "done": 1}))
    level = np.load(cache.folder / "level1.npy", mmap_mode="r+")
    level[1:] = 0
    level.flush()
    with pytest.raises(ValueError, match="built for 1 of 3 images"):
        FeatureCache(cache.folder, cache_key(cfg.model, data, model))
    again = ensure_feature_cache("auto", data, model, cfg.model)
    assert torch.equal(again.features(2, True).levels[1], reference)

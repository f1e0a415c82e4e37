"""Checkpoint files: round trip, every kind of bad file → CheckpointError naming it, no pickle."""
import json
import os
import struct

import numpy as np
import pytest
import torch
from safetensors.torch import save_file
from torch import nn

from perspectivenet_core.checkpoint import (
    FORMAT_VERSION, CheckpointError, load_checkpoint, load_state_strict, make_provenance, read_metadata,
    save_checkpoint,
)
from perspectivenet_core.engine.state import load_state, rng_state, save_state, set_rng_state

NAMES = ["chair", "table"]


class Small(nn.Module):
    def __init__(self, width: int = 4) -> None:
        super().__init__()
        self.fc = nn.Linear(3, width)
        self.norm = nn.BatchNorm1d(width)
        self.register_buffer("class_mean_sizes", torch.tensor([[0.5, 0.9, 0.5], [1.2, 0.75, 0.8]]))

    def forward(self, x):
        return self.norm(self.fc(x))


def _save(path, model=None, **kw):
    model = model or Small()
    args = dict(config={"width": 4}, class_names=NAMES, provenance=make_provenance(iterations=3, data="x.json"))
    args.update(kw)
    return save_checkpoint(path, model, **args)


def test_round_trip(tmp_path):
    torch.manual_seed(0)
    model = Small()
    model(torch.rand(5, 3))  # non-trivial running statistics
    path = _save(tmp_path / "sub" / "c.safetensors", model)
    state, meta = load_checkpoint(path)
    assert state.keys() == model.state_dict().keys()
    for k, v in model.state_dict().items():
        assert torch.equal(state[k], v), k
    assert meta.format_version == FORMAT_VERSION and meta.class_names == NAMES and meta.config == {"width": 4}
    np.testing.assert_allclose(meta.class_mean_sizes, model.class_mean_sizes.numpy(), rtol=0, atol=1e-7)
    assert meta.provenance["iterations"] == 3 and meta.provenance["data"] == "x.json"
    assert "date" in meta.provenance and "git_commit" in meta.provenance
    other = Small()
    load_state_strict(other, state, path)
    assert torch.equal(other.fc.weight, model.fc.weight)
    assert not list(tmp_path.glob("sub/.*.tmp")), "temporary file left behind"


def _assert_error(path, words):
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path)
    msg = str(info.value)
    assert str(path) in msg, msg
    for w in words:
        assert w in msg, msg


def test_truncated(tmp_path):
    path = _save(tmp_path / "c.safetensors")
    data = path.read_bytes()
    for cut, words in ((len(data) - 7, ["truncated"]), (40, ["header length"]), (5, ["not a safetensors"])):
        bad = tmp_path / f"cut{cut}.safetensors"
        bad.write_bytes(data[:cut])
        _assert_error(bad, words)


def test_random_bytes_and_missing(tmp_path):
    bad = tmp_path / "random.safetensors"
    bad.write_bytes(np.random.default_rng(0).bytes(4096))
    _assert_error(bad, ["not a safetensors"])
    _assert_error(tmp_path / "absent.safetensors", ["no such file"])
    header = b'{"a": 1'  # plausible length, not JSON
    (tmp_path / "nojson.safetensors").write_bytes(struct.pack("<Q", len(header)) + header)
    _assert_error(tmp_path / "nojson.safetensors", ["not JSON"])
    (tmp_path / "empty.safetensors").write_bytes(b"")
    _assert_error(tmp_path / "empty.safetensors", ["not a safetensors", "only 0 bytes"])
    (tmp_path / "folder.safetensors").mkdir()
    _assert_error(tmp_path / "folder.safetensors", ["not a file"])


def test_foreign_safetensors(tmp_path):
    plain = tmp_path / "plain.safetensors"
    save_file({"w": torch.zeros(2)}, str(plain))
    _assert_error(plain, ["without metadata"])
    other = tmp_path / "other.safetensors"
    save_file({"w": torch.zeros(2)}, str(other), metadata={"format": "pt"})
    _assert_error(other, ["lacks", "config"])


def test_wrong_version_and_bad_fields(tmp_path):
    model = Small()
    good = _save(tmp_path / "good.safetensors", model)
    meta = dict(read_metadata(good).__dict__)
    base = {"format": FORMAT_VERSION, "config": json.dumps(meta["config"]), "class_names": json.dumps(NAMES),
            "class_mean_sizes": json.dumps(meta["class_mean_sizes"].tolist()), "provenance": "{}"}
    cases = [({"format": "perspectivenet-0"}, ["perspectivenet-0", FORMAT_VERSION]),
             ({"class_mean_sizes": "[[1, 2, 3]]"}, ["class_mean_sizes", "(1, 3)"]),
             ({"config": "{oops"}, ["config", "JSON"])]
    for i, (change, words) in enumerate(cases):
        path = tmp_path / f"bad{i}.safetensors"
        save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(path), metadata={**base, **change})
        _assert_error(path, words)


def test_tensors_not_matching(tmp_path):
    path = _save(tmp_path / "c.safetensors", Small(width=4))
    state, _ = load_checkpoint(path)
    with pytest.raises(CheckpointError) as info:
        load_state_strict(Small(width=5), state, path)
    assert str(path) in str(info.value) and "shape mismatch" in str(info.value) and "fc.weight" in str(info.value)
    del state["fc.bias"]
    with pytest.raises(CheckpointError, match="missing 1: fc.bias"):
        load_state_strict(Small(width=4), state, path)


class _Bomb:
    """Unpickling this runs os.system — which must never happen when loading a checkpoint."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_never_unpickles(tmp_path):
    marker = tmp_path / "unpickled"
    evil = tmp_path / "evil.safetensors"
    torch.save({"model": _Bomb(marker)}, evil)  # a pickle (zip) file under a safetensors name
    _assert_error(evil, ["not a safetensors"])
    with pytest.raises(CheckpointError):
        load_state(evil)
    assert not marker.exists()


def test_save_validates_sizes(tmp_path):
    with pytest.raises(ValueError, match=r"\(3, 3\)"):
        _save(tmp_path / "c.safetensors", class_names=["a", "b", "c"])


def test_train_state_round_trip(tmp_path):
    torch.manual_seed(1)
    model = Small()
    opt = torch.optim.SGD(model.parameters(), lr=0.1, momentum=0.9, weight_decay=1e-4)
    model(torch.rand(6, 3)).square().sum().backward()
    opt.step()
    state = {"iteration": 7, "optimizer": opt.state_dict(), "rng": rng_state(), "cfg": {"lr_steps": [3, 4]},
             "pair": (1, 2.5, None)}
    path = save_state(tmp_path / "state.safetensors", state)
    expected = (torch.rand(3), np.random.rand(), __import__("random").random())
    back = load_state(path)
    assert back["iteration"] == 7 and back["cfg"] == {"lr_steps": [3, 4]} and back["pair"] == (1, 2.5, None)
    set_rng_state(back["rng"])
    assert torch.equal(torch.rand(3), expected[0]) and np.random.rand() == expected[1]
    assert __import__("random").random() == expected[2]
    opt2 = torch.optim.SGD(model.parameters(), lr=0.1, momentum=0.9, weight_decay=1e-4)
    opt2.load_state_dict(back["optimizer"])
    for k, v in opt.state_dict()["state"].items():
        assert torch.equal(opt2.state_dict()["state"][k]["momentum_buffer"], v["momentum_buffer"])
    assert opt2.state_dict()["param_groups"] == opt.state_dict()["param_groups"]
    with pytest.raises(CheckpointError, match="not a training-state"):
        load_state(_save(tmp_path / "model.safetensors"))


def test_load_model_rejects_weights_that_do_not_fit_the_config(tmp_path):
    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import load_model
    from perspectivenet_core.model import ModelConfig, build_model

    cfg = ModelConfig.tiny()
    model = build_model(cfg)
    good = save_checkpoint(tmp_path / "good.safetensors", model, config=cfg, class_names=CLASSES, provenance={})
    loaded, meta = load_model(good)
    assert not loaded.training and meta.model_config() == cfg
    for k, v in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[k], v), k
    narrower = save_checkpoint(tmp_path / "narrow.safetensors", model, config=ModelConfig.tiny(fc_dim=48),
                               class_names=CLASSES, provenance={})
    with pytest.raises(CheckpointError, match=r"narrow.safetensors.*shape mismatch.*fc6"):
        load_model(narrower)
    bad_cfg = save_checkpoint(tmp_path / "badcfg.safetensors", model, config={**cfg.to_dict(), "fc_dimm": 3},
                              class_names=CLASSES, provenance={})
    with pytest.raises(CheckpointError, match=r"badcfg.safetensors.*fc_dimm"):
        load_model(bad_cfg)


def test_load_model_does_not_need_the_training_time_backbone_file(tmp_path):
    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import load_model
    from perspectivenet_core.model import ModelConfig, build_model

    cfg = ModelConfig.tiny()
    model = build_model(cfg)
    config = {**cfg.to_dict(), "backbone_weights": str(tmp_path / "gone" / "resnet18.pth")}
    path = save_checkpoint(tmp_path / "c.safetensors", model, config=config, class_names=CLASSES, provenance={})
    loaded, meta = load_model(path)
    assert meta.config["backbone_weights"].endswith("resnet18.pth")
    assert torch.equal(loaded.state_dict()["backbone.body.conv1.weight"],
                       model.state_dict()["backbone.body.conv1.weight"])

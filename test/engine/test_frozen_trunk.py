"""Frozen-trunk training, separate learning rates for pretrained and new parameters, and the options' errors."""
import dataclasses

import pytest
import torch

from engine_helpers import frozen_lite_train_config, lite_trunk_file
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.config import TrainConfig

CPU = torch.device("cpu")


def test_the_trunk_does_not_change_during_a_frozen_run(synth_json, tmp_path):
    # BatchNorm (not frozen BN): a trunk left in training mode would update its running statistics.
    cfg = frozen_lite_train_config(lite_trunk_file(tmp_path / "w.safetensors"), model=dict(
        norm="bn", rpn_pre_nms_top_n_train=200, rpn_post_nms_top_n_train=100, box_batch_size_per_image=32))
    trainer = build_trainer(cfg, synth_json, tmp_path / "run", device=CPU, progress=False)
    model = trainer.model
    trunk_before = {k: v.clone() for k, v in model.backbone.trunk.state_dict().items()}
    fpn_before = {k: v.clone() for k, v in model.backbone.fpn.state_dict().items()}
    assert not any(p.requires_grad for p in model.backbone.trunk.parameters())
    optimised = {id(p) for group in trainer.optimizer.param_groups for p in group["params"]}
    assert not optimised & {id(p) for p in model.backbone.trunk.parameters()}
    model.train()  # as Trainer.train does; the trunk stays in eval mode whatever the model's mode
    assert not model.backbone.trunk.training and model.backbone.fpn.training
    for it in (0, 1):
        trainer.step(it, [trainer.source[n] for n in (2 * it, 2 * it + 1)])
    for k, v in model.backbone.trunk.state_dict().items():
        assert torch.equal(v, trunk_before[k]), k  # weights and BatchNorm statistics
    assert all(p.grad is None for p in model.backbone.trunk.parameters())  # no backward went through it
    assert any(not torch.equal(v, fpn_before[k]) for k, v in model.backbone.fpn.state_dict().items())


def test_pretrained_and_new_parameters_get_their_own_learning_rates(synth_json, tmp_path):
    weights = lite_trunk_file(tmp_path / "w.safetensors")
    cfg = frozen_lite_train_config(weights, max_iters=2, warmup_iters=1, lr=1e-2, pretrained_lr=1e-3,
                                   model=dict(frozen_trunk=False, freeze_at=3))
    trainer = build_trainer(cfg, synth_json, tmp_path / "run", device=CPU, progress=False)
    new, pretrained = trainer.optimizer.param_groups
    names = {id(p): name for name, p in trainer.model.named_parameters()}
    assert {names[id(p)].split(".")[:2] == ["backbone", "trunk"] for p in pretrained["params"]} == {True}
    assert not any(names[id(p)].startswith("backbone.trunk.") for p in new["params"])
    trunk_trainable = [p for p in trainer.model.backbone.trunk.parameters() if p.requires_grad]
    assert len(pretrained["params"]) == len(trunk_trainable) > 0  # blocks 2.. train, stem and blocks 0-1 frozen
    batch = [trainer.source[n] for n in (0, 1)]
    for it in (0, 1):
        trainer.step(it, batch)
        assert new["lr"] == pytest.approx(cfg.lr_at(it)) and pretrained["lr"] == pytest.approx(cfg.lr_at(it) / 10)
    # without pretrained_lr, one group at lr as before
    one = build_trainer(dataclasses.replace(cfg, pretrained_lr=None), synth_json, tmp_path / "one", device=CPU,
                        progress=False)
    assert len(one.optimizer.param_groups) == 1


@pytest.mark.parametrize("overrides, names", [
    (dict(feature_cache="auto", model=dict(frozen_trunk=False, freeze_at=3)), ["feature_cache", "frozen_trunk"]),
    (dict(feature_cache="auto", photometric=0.5), ["feature_cache", "photometric=0.5"]),
    (dict(pretrained_lr=1e-4), ["pretrained_lr", "frozen_trunk=True"]),
    (dict(pretrained_lr=1e-4, model=dict(frozen_trunk=False, freeze_at=0, backbone_weights=None, norm="bn")),
     ["pretrained_lr", "backbone_weights=None"]),
])
def test_contradicting_options_are_named(tmp_path, overrides, names):
    with pytest.raises(ValueError) as err:
        frozen_lite_train_config(tmp_path / "w.safetensors", **overrides)
    for name in names:
        assert name in str(err.value)


def test_frozen_trunk_needs_a_lite_trunk_and_weights():
    from perspectivenet_core.model.config import ModelConfig

    with pytest.raises(ValueError, match="frozen_trunk=True is implemented for backbone in"):
        ModelConfig.tiny(frozen_trunk=True, backbone_weights="w.pth")
    with pytest.raises(ValueError, match="frozen_trunk=True needs backbone_weights"):
        ModelConfig.lite(frozen_trunk=True, backbone_weights=None, freeze_at=0)
    assert TrainConfig.lite().feature_cache is None and TrainConfig.lite().pretrained_lr is None  # today's recipe

"""The FPN behind a frozen ImageNet trunk is normalised, so the RoI heads' input keeps its scale.

Without a norm, the FPN layers trained on the frozen Lite0 trunk grew (AdamW at 1e-3) until the RoI
features averaged |x| ≈ 24 and the 3D and perspective-point heads' first pre-activations ≈ 1,400: the
heads saturated and output their class prior. GroupNorm after each FPN convolution (``fpn_norm: gn``,
the lite preset's and config/train_frozen.yaml's) makes the RoI features independent of the FPN weights' scale.
Checkpoints written before keep their FPN (no norm).
"""
from __future__ import annotations

from pathlib import Path

import pytest
import torch
from torch import nn

from perspectivenet_core.engine.config import load_train_config
from perspectivenet_core.model import ModelConfig, build_model

REPO = Path(__file__).resolve().parents[2]


def _roi_feature_scale(model, image: torch.Tensor) -> float:
    model.eval()
    with torch.no_grad():
        image_list, _ = model.transform([image])
        features = model.backbone(image_list.tensors)
        boxes = torch.tensor([[20.0, 30.0, 120.0, 150.0], [150.0, 60.0, 300.0, 200.0]])
        pooled = model.roi_heads.box_roi_pool(features, [boxes], image_list.image_sizes)
    return float(pooled.abs().mean())


@pytest.mark.slow
@pytest.mark.parametrize("fpn_norm, invariant", [(None, True), ("auto", False)])
def test_roi_features_keep_their_scale_whatever_the_fpn_weights_with_groupnorm(fpn_norm, invariant):
    import dataclasses

    config = load_train_config(REPO / "config" / "train_frozen.yaml").model  # the recipe's network
    if fpn_norm is not None:  # the network of the models before: no norm after the frozen-BN trunk
        config = dataclasses.replace(config, fpn_norm=fpn_norm)
    torch.manual_seed(0)
    model = build_model(config)
    image = torch.rand(3, 240, 320, generator=torch.Generator().manual_seed(1))
    before = _roi_feature_scale(model, image)
    with torch.no_grad():
        for module in model.backbone.fpn.modules():
            if isinstance(module, nn.Conv2d):
                module.weight.mul_(10.0)  # what training did to the un-normalised FPN, and more
    after = _roi_feature_scale(model, image)
    if invariant:  # the recipe: GroupNorm after each FPN convolution
        assert 0.3 < before < 3.0, before
        assert after == pytest.approx(before, rel=0.05), (before, after)
    else:  # no norm (the models before): the scale follows the weights, as training made it do
        assert after > 5 * before, (before, after)


def test_fpn_norm_choices_and_old_configs():
    assert ModelConfig.lite().fpn_norm == "gn"
    old = {k: v for k, v in ModelConfig.lite().to_dict().items() if k != "fpn_norm"}  # a checkpoint of before
    assert ModelConfig.from_dict(old).fpn_norm == "auto"
    from perspectivenet_core.model.backbone import fpn_norm_layer

    assert fpn_norm_layer(ModelConfig.from_dict(old)) is None  # frozen-BN trunk, "auto": no norm, as before
    assert isinstance(fpn_norm_layer(ModelConfig.lite(fpn_norm="gn"))(128), nn.GroupNorm)
    assert fpn_norm_layer(ModelConfig.lite(fpn_norm="none")) is None
    with pytest.raises(ValueError, match="fpn_norm"):
        ModelConfig.compact(fpn_norm="gn")
    with pytest.raises(ValueError, match="fpn_norm"):
        ModelConfig.lite(fpn_norm="batch")

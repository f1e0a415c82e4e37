"""Backbones: ResNet-FPN and MobileNetV3-FPN from torchvision, randomly initialised.

Nothing is ever downloaded: torchvision builders run with ``weights=None`` and a
trunk is optionally filled from a local torchvision state-dict file
(``ModelConfig.backbone_weights``: ``.safetensors``, or ``.pth``/``.pt`` read with
``torch.load(weights_only=True)``).

Norm layers (``ModelConfig.norm``): the model trains from scratch here, so the default
is GroupNorm (batch-size independent; He et al., "Rethinking ImageNet Pre-training",
train detectors from scratch with GN). BatchNorm is offered for large batches;
frozen BatchNorm only makes sense with pretrained weights and requires them.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

import torch
from torch import nn
from torchvision.models import mobilenet_v3_large, resnet
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.ops.misc import FrozenBatchNorm2d

from .config import ModelConfig

#: torchvision's ResNet trunk stages that feed the FPN (strides 4, 8, 16, 32).
RESNET_RETURN_LAYERS = {"layer1": "0", "layer2": "1", "layer3": "2", "layer4": "3"}


def norm_layer(cfg: ModelConfig) -> Callable[[int], nn.Module]:
    """The ``norm_layer(num_channels)`` factory selected by ``cfg.norm``."""
    if cfg.norm == "gn":
        return lambda ch: nn.GroupNorm(math.gcd(cfg.gn_groups, ch), ch)
    if cfg.norm == "bn":
        return nn.BatchNorm2d
    return FrozenBatchNorm2d


def build_backbone(cfg: ModelConfig, *, load_weights: bool = True
                   ) -> tuple[BackboneWithFPN, AnchorGenerator, list[str]]:
    """Trunk + FPN, the matching anchor generator and the FPN levels RoIAlign pools from.

    ``load_weights=False`` skips ``cfg.backbone_weights`` (a checkpoint's state dict follows).

    Returns:
        (backbone with ``out_channels == cfg.fpn_channels``, anchor generator, featmap names)
    """
    norm = norm_layer(cfg)
    ratios = tuple(cfg.aspect_ratios)
    if cfg.backbone == "mobilenet_v3_large":
        trunk = mobilenet_v3_large(weights=None, norm_layer=norm).features
        _load_weights(trunk, cfg.backbone_weights if load_weights else None, prefix="features.")
        # Outputs of the stride-16 and stride-32 stages: the block before the last strided block
        # (``_is_cn``) and the last block. (torchvision's mobilenet_backbone returns the first and
        # last block of the stride-32 stage, i.e. two stride-32 maps.)
        last_strided = [i for i, block in enumerate(trunk) if getattr(block, "_is_cn", False)][-1]
        chosen = [last_strided - 1, len(trunk) - 1]
        backbone = BackboneWithFPN(
            trunk, {str(i): str(k) for k, i in enumerate(chosen)}, [trunk[i].out_channels for i in chosen],
            cfg.fpn_channels, norm_layer=norm,
        )
        names = ["0", "1"]
        anchors = AnchorGenerator((tuple(cfg.anchor_sizes),) * 3, (ratios,) * 3)
    else:
        trunk = getattr(resnet, cfg.backbone)(weights=None, norm_layer=norm)
        _load_weights(trunk, cfg.backbone_weights if load_weights else None, prefix="", skip=("fc.",))
        stage2 = trunk.inplanes // 8  # channels of layer1's output (64 for basic blocks, 256 bottleneck)
        backbone = BackboneWithFPN(
            trunk, RESNET_RETURN_LAYERS, [stage2 * 2**i for i in range(4)], cfg.fpn_channels, norm_layer=norm
        )
        names = ["0", "1", "2", "3"]
        if len(cfg.anchor_sizes) != 5:
            raise ValueError(f"ModelConfig.anchor_sizes={cfg.anchor_sizes!r}: ResNet-FPN has 5 levels, "
                             "give one size per level")
        anchors = AnchorGenerator(tuple((s,) for s in cfg.anchor_sizes), (ratios,) * 5)
    return backbone, anchors, names


def _load_weights(module: nn.Module, path: str | None, *, prefix: str, skip: tuple[str, ...] = ()) -> None:
    """Fill ``module`` from a torchvision state dict at ``path`` (keys under ``prefix``)."""
    if path is None:
        return
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"backbone_weights: no such file {str(file)!r}")
    if file.suffix == ".safetensors":
        from safetensors.torch import load_file

        state = load_file(str(file))
    else:
        state = torch.load(file, map_location="cpu", weights_only=True)
    state = {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix) and not k.startswith(skip)}
    own = {k: v for k, v in module.state_dict().items() if not k.startswith(skip)}
    # FrozenBatchNorm2d has no batch counter; a BatchNorm checkpoint's counters are not weights.
    state = {k: v for k, v in state.items() if k in own or not k.endswith("num_batches_tracked")}
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    if missing or unexpected:
        raise ValueError(f"backbone_weights {str(file)!r} does not match the trunk: missing {missing[:5]} "
                         f"(of {len(missing)}), unexpected {unexpected[:5]} (of {len(unexpected)}); "
                         "GroupNorm trunks cannot load BatchNorm weights (use norm='bn' or 'frozen_bn')")
    bad = [k for k in own if own[k].shape != state[k].shape]
    if bad:
        raise ValueError(f"backbone_weights {str(file)!r}: shape mismatch at {bad[:5]}")
    result = module.load_state_dict(state, strict=False)
    assert not result.unexpected_keys and set(result.missing_keys) <= set(module.state_dict()) - set(own)


"""The frozen trunk's output as a model input: what a feature cache hands the network instead of images.

With ``ModelConfig.frozen_trunk`` the trunk's stride-8/16/32 maps of an image never change, so
they can be computed once (engine/feature_cache.py) and the network trained from them:
``PerspectiveNet(TrunkFeatures(...), targets)`` runs the FPN, the RPN, the RoI heads and the
camera head exactly as ``PerspectiveNet(images, targets)`` does after its transform and trunk.

Convention: the maps are those of the transform's output — each image resized by the model's
transform (``image_size`` → ``resized_size``), normalised and zero-padded to ``padded_size``
(a multiple of 32) — one size for every image of a batch, so a batch's padding is each image's.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass(frozen=True)
class TrunkFeatures:
    """A batch of trunk outputs and the image geometry behind them.

    Attributes:
        levels (list[Tensor[B, C_l, H_l, W_l]]): the trunk's maps, finest first (strides 8, 16, 32).
        image_size: (H, W) of the images the targets are in (the dataset's images).
        resized_size: (H, W) after the model's transform resized them (before padding).
        padded_size: (H, W) of the padded batch the trunk ran on.
    """

    levels: list[Tensor]
    image_size: tuple[int, int]
    resized_size: tuple[int, int]
    padded_size: tuple[int, int]

    def __post_init__(self) -> None:
        if not self.levels or len({int(f.shape[0]) for f in self.levels}) != 1:
            raise ValueError(f"TrunkFeatures.levels must be maps of one batch size; got shapes "
                             f"{[tuple(f.shape) for f in self.levels]}")

    def __len__(self) -> int:
        return int(self.levels[0].shape[0])

    @staticmethod
    def cat(parts: list[TrunkFeatures]) -> TrunkFeatures:
        """One batch of several (each of one image, say); all must share the image geometry."""
        geometry = {(p.image_size, p.resized_size, p.padded_size) for p in parts}
        if len(geometry) != 1:
            raise ValueError(f"TrunkFeatures.cat: the parts have different image sizes {sorted(geometry)}; "
                             "a batch needs one (image, resized, padded) size")
        levels = [torch.cat([p.levels[i] for p in parts]) for i in range(len(parts[0].levels))]
        return TrunkFeatures(levels, *geometry.pop())

    def to(self, device: torch.device | str, dtype: torch.dtype = torch.float32) -> TrunkFeatures:
        """The maps on ``device`` as ``dtype`` (a cache stores float16; the network runs in float32)."""
        return TrunkFeatures([f.to(device, dtype, non_blocking=True) for f in self.levels],
                             self.image_size, self.resized_size, self.padded_size)

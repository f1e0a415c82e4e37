"""The PerspectiveNet network (torchvision Faster R-CNN + perspective-point and 3D branches) and its losses.

``build_model(ModelConfig.tiny())`` gives a small random model; see ``config.py`` for the
presets and the ablation switches, ``losses.py`` for every loss term.
"""
from .coder import BinResidualCoder, decode_size, encode_size
from .config import ABLATIONS, LossConfig, ModelConfig, ablation
from .perspectivenet import PerspectiveNet, build_model
from .roi_heads import PerspectiveRoIHeads

__all__ = [
    "ABLATIONS", "BinResidualCoder", "LossConfig", "ModelConfig", "PerspectiveNet", "PerspectiveRoIHeads",
    "ablation", "build_model", "decode_size", "encode_size",
]

"""``EvalConfig``: the settings of one evaluation, and the class merge of protocol "coop"."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..categories import MERGED_CLASSES
from .omni3d_protocol import OMNI3D_AREA_RANGES, Omni3DFilter

#: The evaluation protocols: the paper's (SUN RGB-D / CooP) and Omni3D's own.
PROTOCOLS = ("coop", "omni3d")

#: Omni3D's depth ranges (metres), cubercnn/evaluation/omni3d_evaluation.py (Omni3DParams).
OMNI3D_DEPTH_RANGES: dict[str, tuple[float, float]] = {
    "all": (0.0, 1e5), "near": (0.0, 10.0), "medium": (10.0, 35.0), "far": (35.0, 1e5)}


@dataclass
class EvalConfig:
    """Evaluation settings."""

    iou_threshold: float = 0.15  # main 3D IoU threshold (SUN RGB-D / CooP / PerspectiveNet)
    extra_iou_thresholds: tuple[float, ...] = (0.25, 0.5)  # further VOC AP3D thresholds
    iou2d_threshold: float = 0.5  # AP2D and the error matching
    omni3d_iou_thresholds: tuple[float, ...] = tuple(np.round(np.linspace(0.05, 0.5, 10), 10).tolist())
    omni3d_iou2d_thresholds: tuple[float, ...] = tuple(np.round(np.linspace(0.5, 0.95, 10), 10).tolist())
    omni3d_depth_ranges: dict[str, tuple[float, float]] = field(default_factory=lambda: dict(OMNI3D_DEPTH_RANGES))
    omni3d_max_dets: int = 100  # per image and class (COCO maxDets)
    min_visibility: float = 0.0  # GT with visibility below → ignored
    max_truncation: float = 1.0  # GT with truncation above → ignored
    merge_classes: bool = True  # recycle_bin + garbage_bin → bin (protocol "coop" only)
    curve_points: int = 200  # PR-curve samples kept in the report
    protocol: str = "coop"  # "coop": the paper's; "omni3d": Omni3D's own, on Omni3D data (see evaluator.py)
    omni3d_filter: Omni3DFilter = field(default_factory=Omni3DFilter)  # protocol "omni3d": its GT ignore rules
    omni3d_area_ranges: dict[str, tuple[float, float]] = field(
        default_factory=lambda: dict(OMNI3D_AREA_RANGES))  # Omni3D AP2D split by 2D box area, px²

    def __post_init__(self) -> None:
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"EvalConfig.protocol must be one of {PROTOCOLS}; got {self.protocol!r}")
        if self.protocol == "omni3d" and (self.min_visibility != 0.0 or self.max_truncation != 1.0):
            raise ValueError(f"EvalConfig.min_visibility / max_truncation ({self.min_visibility} / "
                             f"{self.max_truncation}) apply to protocol 'coop' only; protocol 'omni3d' ignores "
                             "ground truth by omni3d_filter")
        for name in ("iou_threshold", "iou2d_threshold"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"EvalConfig.{name} must be in (0, 1]; got {getattr(self, name)}")
        if not 0.0 <= self.min_visibility <= 1.0 or not 0.0 <= self.max_truncation <= 1.0:
            raise ValueError(f"EvalConfig.min_visibility / max_truncation must be in [0, 1]; "
                             f"got {self.min_visibility} / {self.max_truncation}")
        if "all" not in self.omni3d_depth_ranges:
            raise ValueError(f"EvalConfig.omni3d_depth_ranges needs an 'all' range; got {self.omni3d_depth_ranges}")


def merges(cfg: EvalConfig) -> bool:
    """Whether ``cfg`` scores recycle_bin and garbage_bin as one class (protocol "coop" only)."""
    return cfg.merge_classes and cfg.protocol == "coop"


def merged(name: str, merge: bool) -> str:
    """The class ``name`` is scored as (its merged class when ``merge``)."""
    if merge:
        for into, members in MERGED_CLASSES.items():
            if name in members:
                return into
    return name

"""Predictor: a checkpoint → 3D detections for RGB images. Numpy in, numpy out.

>>> predictor = Predictor.from_checkpoint("run/model.safetensors")      # doctest: +SKIP
>>> dets = predictor.predict(image_rgb, K, pitch=0.1, roll=0.0)          # doctest: +SKIP
>>> dets.boxes3d.shape, dets.corners_cam.shape                           # doctest: +SKIP
((N, 7), (N, 8, 3))

Images of any size are accepted: the model resizes them to its input size and scales K
itself, and reports boxes and points in the pixels of the image passed in.

Convention:
    ``class_ids`` are 0-based indices into ``class_names`` (model label − 1);
    ``boxes3d`` are ``(cx, cy, cz, dx, dy, dz, yaw)`` in the level frame L;
    ``corners_cam`` are the 8 corners (order a … h) in the camera optical frame.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from .checkpoint import CheckpointMeta, load_model
from .device import resolve_device
from .geometry import box_corners, clip_boxes2d, level_to_camera

DEFAULT_CHECKPOINT = "models/default.safetensors"  # inside the perspectivenet_core package


def default_checkpoint_path() -> Path:
    """The checkpoint shipped with the package (it may not exist in a development checkout)."""
    return Path(str(resources.files("perspectivenet_core").joinpath(DEFAULT_CHECKPOINT)))


@dataclass
class Detections:
    """Detections in one image; N objects, sorted by decreasing score."""

    class_ids: np.ndarray  # (N,) int64, 0-based into class_names
    class_names: list[str]  # (N,) the class of each detection
    scores: np.ndarray  # (N,) float32 in [0, 1]
    boxes2d: np.ndarray  # (N, 4) float32 (x1, y1, x2, y2), pixels of the input image, inside its frame
    points: np.ndarray  # (N, 9, 2) float32 perspective points [centre, a … h], input pixels
    boxes3d: np.ndarray  # (N, 7) float32 boxes in L
    corners_cam: np.ndarray  # (N, 8, 3) float32 corners a … h in the camera optical frame, metres
    pitch: float  # camera pitch used, radians (given, or the camera head's estimate)
    roll: float  # camera roll used, radians

    def __len__(self) -> int:
        return int(self.scores.shape[0])

    def select(self, keep: np.ndarray) -> Detections:
        """The detections where ``keep`` (bool (N,) mask or integer indices) holds, in their order."""
        keep = np.asarray(keep)
        index = np.flatnonzero(keep) if keep.dtype == bool else keep.astype(np.int64)
        if keep.dtype == bool and len(keep) != len(self):
            raise ValueError(f"Detections.select: mask of {len(keep)} for {len(self)} detections")
        return Detections(class_ids=self.class_ids[index], class_names=[self.class_names[i] for i in index],
                          scores=self.scores[index], boxes2d=self.boxes2d[index], points=self.points[index],
                          boxes3d=self.boxes3d[index], corners_cam=self.corners_cam[index],
                          pitch=self.pitch, roll=self.roll)

    def finite(self) -> np.ndarray:
        """(N,) bool: the detections whose every number (score, 2D box, points, 3D box, corners) is finite.

        All False when the camera's pitch or roll is not finite. Intrinsics at the edge of the
        physical range can overflow the geometry (fx = 1e300 made NaN boxes); such a detection
        is dropped (``self.select(self.finite())``), never published.
        """
        if not (np.isfinite(self.pitch) and np.isfinite(self.roll)):
            return np.zeros(len(self), dtype=bool)
        n = len(self)  # explicit widths: reshape(0, -1) cannot infer one, and an empty set is a normal frame
        parts = (self.scores.reshape(n, 1), self.boxes2d.reshape(n, 4), self.points.reshape(n, 18),
                 self.boxes3d.reshape(n, 7), self.corners_cam.reshape(n, 24))
        return np.all(np.isfinite(np.concatenate(parts, axis=1)), axis=1)

    def of_classes(self, names: Sequence[str]) -> Detections:
        """The detections of the classes in ``names`` (empty: all of them)."""
        if not names:
            return self
        wanted = set(names)
        return self.select(np.array([name in wanted for name in self.class_names], dtype=bool))


class Predictor:
    """Runs a PerspectiveNet on numpy images.

    Args:
        model: a PerspectiveNet (put in eval mode on ``device``).
        meta: its checkpoint metadata (class names, config).
        device: ``"cpu"``, ``"cuda"``, ``"cuda:N"`` or ``"auto"``.
    """

    def __init__(self, model: nn.Module, meta: CheckpointMeta, device: str | torch.device = "cpu") -> None:
        self.device = resolve_device(device)
        self.model = model.to(self.device).eval()
        self.meta = meta
        self.config = meta.model_config()
        self.class_names: list[str] = list(meta.class_names)

    @classmethod
    def from_checkpoint(cls, path: str | Path | None = None, device: str | torch.device = "cpu", *,
                        score_threshold: float | None = None, nms_iou: float | None = None,
                        max_detections: int | None = None, input_short_side: int | None = None) -> Predictor:
        """Load ``path`` (default: :func:`default_checkpoint_path`) and apply the post-processing options."""
        if path is None:
            path = default_checkpoint_path()
            if not path.is_file():
                raise FileNotFoundError(
                    f"no default PerspectiveNet checkpoint at {path}. Train one with "
                    f"`perspectivenet-train --config compact --data TRAIN.json --out RUN_DIR` and pass "
                    f"RUN_DIR/model.safetensors, or install a package that ships the default model")
        dev = resolve_device(device)
        model, meta = load_model(path, dev)
        pred = cls(model, meta, dev)
        if score_threshold is not None:
            pred.score_threshold = score_threshold
        if nms_iou is not None:
            pred.nms_iou = nms_iou
        if max_detections is not None:
            pred.max_detections = max_detections
        if input_short_side is not None:
            pred.input_short_side = input_short_side
        return pred

    @property
    def checkpoint_path(self) -> Path:
        """The file the model was loaded from."""
        return self.meta.path

    # ------------------------------------------------------------ options
    @property
    def score_threshold(self) -> float:
        return float(self.model.roi_heads.score_thresh)

    @score_threshold.setter
    def score_threshold(self, value: float) -> None:
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"score_threshold must be in [0, 1]; got {value}")
        self.model.roi_heads.score_thresh = float(value)

    @property
    def nms_iou(self) -> float:
        return float(self.model.roi_heads.nms_thresh)

    @nms_iou.setter
    def nms_iou(self, value: float) -> None:
        if not 0.0 < value <= 1.0:
            raise ValueError(f"nms_iou must be in (0, 1]; got {value}")
        self.model.roi_heads.nms_thresh = float(value)

    @property
    def max_detections(self) -> int:
        return int(self.model.roi_heads.detections_per_img)

    @max_detections.setter
    def max_detections(self, value: int) -> None:
        if int(value) != value or value < 1:
            raise ValueError(f"max_detections must be a positive integer; got {value}")
        self.model.roi_heads.detections_per_img = int(value)

    @property
    def input_short_side(self) -> int:
        min_size = self.model.transform.min_size
        return int(min_size[0] if isinstance(min_size, (tuple, list)) else min_size)

    @input_short_side.setter
    def input_short_side(self, value: int | None) -> None:
        """Short side the model resizes inputs to (None: the trained size); the long-side cap scales along."""
        base_min, base_max = self.config.min_size, self.config.max_size
        value = base_min if value is None else value
        if int(value) != value or value < 16:
            raise ValueError(f"input_short_side must be an integer >= 16 (or None); got {value}")
        self.model.transform.min_size = (int(value),)
        self.model.transform.max_size = int(round(value * base_max / base_min))

    # ------------------------------------------------------------ prediction
    def predict(self, image_rgb: np.ndarray, K: np.ndarray, pitch: float | None = None,
                roll: float | None = None) -> Detections:
        """Detect objects in one image.

        Args:
            image_rgb: (H, W, 3) uint8 RGB.
            K: (3, 3) intrinsics of this image (pixels of ``image_rgb``).
            pitch, roll: camera orientation in radians; both None → the model's camera head.

        Returns:
            :class:`Detections` in ``image_rgb``'s pixel coordinates.
        """
        return self.predict_batch([image_rgb], [K], None if pitch is None else [pitch],
                                  None if roll is None else [roll])[0]

    def predict_batch(self, images: Sequence[np.ndarray], Ks: Sequence[np.ndarray],
                      pitches: Sequence[float | None] | None = None,
                      rolls: Sequence[float | None] | None = None) -> list[Detections]:
        """:meth:`predict` for several images; images of equal size share one forward pass."""
        n = len(images)
        pitches = [None] * n if pitches is None else list(pitches)
        rolls = [None] * n if rolls is None else list(rolls)
        if not len(Ks) == len(pitches) == len(rolls) == n:
            raise ValueError(f"predict_batch: {n} images but {len(Ks)} K, {len(pitches)} pitches, "
                             f"{len(rolls)} rolls")
        inputs = [self._prepare(i, images[i], Ks[i], pitches[i], rolls[i]) for i in range(n)]
        groups: dict[tuple[int, int], list[int]] = {}
        for i, (img, _) in enumerate(inputs):
            groups.setdefault(tuple(img.shape[-2:]), []).append(i)
        out: list[Detections | None] = [None] * n
        with torch.inference_mode():
            for idx in groups.values():
                results = self.model([inputs[i][0] for i in idx], cameras=[inputs[i][1] for i in idx])
                for i, res in zip(idx, results):
                    out[i] = self._detections(res, images[i].shape[1], images[i].shape[0])
        return out  # type: ignore[return-value]

    def _prepare(self, i: int, image: np.ndarray, K: np.ndarray, pitch: float | None,
                 roll: float | None) -> tuple[Tensor, dict[str, Any]]:
        where = f"image {i}" if i else "image"
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            desc = (f"shape {image.shape} dtype {image.dtype}" if isinstance(image, np.ndarray)
                    else type(image).__name__)
            raise ValueError(f"{where} must be an HxWx3 uint8 RGB array; got {desc}")
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3) or not np.isfinite(K).all():
            raise ValueError(f"K of {where} must be a finite 3x3 matrix; got shape {K.shape}: {K.tolist()}")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K of {where} must have positive focal lengths; got fx={K[0, 0]}, fy={K[1, 1]}")
        if (pitch is None) != (roll is None):
            raise ValueError(f"{where}: give both pitch and roll, or neither (camera head); "
                             f"got pitch={pitch}, roll={roll}")
        if pitch is None and not self.config.camera_head:
            raise ValueError(f"{where}: pitch/roll not given and this model has no camera head "
                             f"(ModelConfig.camera_head=False); pass the camera's pitch and roll")
        if pitch is not None and not (np.isfinite(pitch) and np.isfinite(roll)):
            raise ValueError(f"{where}: pitch and roll must be finite; got pitch={pitch}, roll={roll}")
        tensor = torch.from_numpy(np.ascontiguousarray(image)).to(self.device).permute(2, 0, 1).float().div_(255.0)
        cam = {"K": torch.as_tensor(K, dtype=torch.float32, device=self.device),
               "pitch": None if pitch is None else torch.tensor(float(pitch), device=self.device),
               "roll": None if roll is None else torch.tensor(float(roll), device=self.device)}
        return tensor, cam

    def _detections(self, res: dict[str, Tensor], width: int, height: int) -> Detections:
        def np32(key: str) -> np.ndarray:
            return res[key].detach().to("cpu", torch.float32).numpy()

        # The network clips boxes in its resized frame; mapped back that can overshoot the input
        # frame [-1/2, W - 1/2] by up to 1/(2·scale) px: clip again at the input's resolution.
        boxes = clip_boxes2d(np32("boxes").reshape(-1, 4), float(width), float(height)).astype(np.float32)
        ids = res["labels"].detach().to("cpu", torch.int64).numpy() - 1
        boxes3d = np32("boxes3d").reshape(-1, 7)
        pitch, roll = float(res["pitch"]), float(res["roll"])
        corners = level_to_camera(box_corners(boxes3d.astype(np.float64)), pitch, roll).astype(np.float32)
        return Detections(class_ids=ids, class_names=[self.class_names[c] for c in ids], scores=np32("scores"),
                          boxes2d=boxes, points=np32("points").reshape(-1, 9, 2),
                          boxes3d=boxes3d, corners_cam=corners.reshape(-1, 8, 3), pitch=pitch, roll=roll)

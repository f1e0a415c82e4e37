"""Hand-built scenes for the model tests: boxes in L projected with geometry.perspective_points."""
from __future__ import annotations

import torch

from perspectivenet_core.geometry import perspective_points


def make_target(height: int = 128, width: int = 128, *, pitch: float = 0.2, roll: float = 0.05,
                boxes3d: torch.Tensor | None = None, labels: torch.Tensor | None = None,
                ignore: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """A SceneDataset-style target: two gravity-aligned boxes in front of a 100 px focal camera."""
    K = torch.tensor([[100.0 * width / 128, 0, (width - 1) / 2], [0, 100.0 * width / 128, (height - 1) / 2],
                      [0, 0, 1]])
    if boxes3d is None:
        boxes3d = torch.tensor([[-0.5, 0.3, 3.0, 0.8, 0.9, 0.6, 0.4], [0.7, 0.2, 4.0, 1.0, 0.7, 0.5, -0.8]])
    pts = perspective_points(boxes3d, K, torch.tensor(pitch), torch.tensor(roll))
    b2 = torch.cat([pts.amin(1), pts.amax(1)], -1)
    b2 = torch.stack([b2[:, 0].clamp(-0.5, width - 0.5), b2[:, 1].clamp(-0.5, height - 0.5),
                      b2[:, 2].clamp(-0.5, width - 0.5), b2[:, 3].clamp(-0.5, height - 0.5)], -1)
    n = len(boxes3d)
    return {
        "boxes": b2, "labels": torch.tensor([3, 7][:n]) if labels is None else labels, "boxes3d": boxes3d,
        "points": pts, "K": K, "pitch": torch.tensor(pitch), "roll": torch.tensor(roll),
        "ignore": torch.zeros(n, dtype=torch.bool) if ignore is None else ignore,
        "visibility": torch.ones(n), "image_id": torch.tensor(0),
    }


def camera_of(target: dict[str, torch.Tensor], *, given: bool = True) -> dict[str, torch.Tensor | None]:
    """The eval-mode camera dict of a target (pitch/roll None when not given)."""
    return {"K": target["K"], "pitch": target["pitch"] if given else None, "roll": target["roll"] if given else None}

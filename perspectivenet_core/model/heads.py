"""Predictors of the perspective-point, 3D and camera branches, and the feature fusion.

The 2D branch is torchvision's ``TwoMLPHead`` + ``FastRCNNPredictor``; every other RoI
branch also has its own ``TwoMLPHead`` extractor (two FC + ReLU) built in
``perspectivenet.py``, and the modules here map those features to outputs.

Convention: perspective points are predicted in the RoI's *extended* box, normalised to
[0, 1] (``geometry.normalize_points``), in the order [centre, a, …, h]. Class-specific
outputs carry a class dimension C for classes 1..C (index ``label − 1``).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torchvision.models.detection.keypoint_rcnn import KeypointRCNNHeads, KeypointRCNNPredictor

from ..geometry import NUM_PERSPECTIVE_POINTS as P


class TemplatePredictor(nn.Module):
    """Perspective points as a per-class mixture of K templates: ``P̂_c = Σ_k w_ck · T_ck``.

    Templates ``T`` (C×K×9×2) pass a sigmoid scaled to ``value_range`` (the paper's is (0, 1),
    the extended box itself; a wider range reaches GT points outside it), coefficients ``w``
    (C×K) a softmax over k.

    Args:
        in_channels (int): feature width; num_classes (int): C; num_templates (int): K;
        value_range ((float, float)): template output range in extended-RoI coordinates.
    Forward:
        x (Tensor[N, in_channels]) → Tensor[N, C, 9, 2] points in extended-RoI coordinates.
    """

    def __init__(self, in_channels: int, num_classes: int, num_templates: int,
                 value_range: tuple[float, float] = (0.0, 1.0)) -> None:
        super().__init__()
        self.num_classes, self.num_templates = num_classes, num_templates
        self.lo, self.span = float(value_range[0]), float(value_range[1] - value_range[0])
        self.templates = nn.Linear(in_channels, num_classes * num_templates * P * 2)
        self.coefficients = nn.Linear(in_channels, num_classes * num_templates)

    def mixture(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """(templates Tensor[N, C, K, 9, 2], weights Tensor[N, C, K])."""
        C, K = self.num_classes, self.num_templates
        t = self.lo + self.span * torch.sigmoid(self.templates(x)).view(-1, C, K, P, 2)
        return t, F.softmax(self.coefficients(x).view(-1, C, K), dim=-1)

    def forward(self, x: Tensor) -> Tensor:
        t, w = self.mixture(x)
        return torch.einsum("nck,nckpd->ncpd", w, t)

    @torch.no_grad()
    def init_templates(self, centres: Tensor) -> None:
        """Start each template at a data centre: bias = logit of ``centres`` (Tensor[C, K, 9, 2]).

        With the small initial weights the templates then start near the per-class modes of
        the GT point sets (``data.dataset.template_centres``) instead of all at the box centre.
        """
        C, K = self.num_classes, self.num_templates
        if tuple(centres.shape) != (C, K, P, 2):
            raise ValueError(f"template centres must have shape ({C}, {K}, {P}, 2); got {tuple(centres.shape)}")
        u = ((centres.to(self.templates.bias) - self.lo) / self.span).clamp(1e-3, 1 - 1e-3)
        self.templates.bias.copy_(torch.logit(u).reshape(-1))


def mixture_entropy(weights: Tensor) -> Tensor:
    """Mean entropy (nats) of mixture weights Tensor[N, K] (0 for one-hot, ln K for uniform)."""
    if weights.shape[0] == 0:
        return weights.new_zeros(())
    return -(weights * weights.clamp_min(1e-12).log()).sum(-1).mean()


class HeatmapBranch(nn.Module):
    """Mask R-CNN keypoint-style perspective points: conv head, deconv heatmaps, soft-argmax.

    Class-agnostic (as torchvision's keypoint branch): 9 heatmaps per RoI over its
    extended box. Its conv features, averaged and passed through FC + ReLU, are the
    perspective features the 3D branch fuses.

    Forward:
        x (Tensor[N, in_channels, S, S]) RoIAlign of the extended RoI →
        (heatmap logits Tensor[N, 9, 4S, 4S], points Tensor[N, 9, 2] in [0, 1] by soft-argmax,
        features Tensor[N, fc_dim]).
    """

    def __init__(self, in_channels: int, conv_dims: tuple[int, ...], fc_dim: int) -> None:
        super().__init__()
        self.head = KeypointRCNNHeads(in_channels, list(conv_dims))
        self.predictor = KeypointRCNNPredictor(conv_dims[-1], P)
        self.features = nn.Sequential(nn.Linear(conv_dims[-1], fc_dim), nn.ReLU(inplace=True))

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        h = self.head(x)
        logits = self.predictor(h)
        return logits, soft_argmax(logits), self.features(h.mean(dim=(2, 3)))


def soft_argmax(logits: Tensor) -> Tensor:
    """Expected cell-centre position under softmax(logits), in [0, 1] map coordinates.

    Convention: cell j of an M-cell axis has its centre at (j + ½) / M.

    Args:
        logits (Tensor[N, P, H, W]).

    Returns:
        Tensor[N, P, 2] as (x, y).
    """
    N, Pn, H, W = logits.shape
    prob = F.softmax(logits.flatten(2), dim=-1).view(N, Pn, H, W)
    xs = (torch.arange(W, dtype=logits.dtype, device=logits.device) + 0.5) / W
    ys = (torch.arange(H, dtype=logits.dtype, device=logits.device) + 0.5) / H
    return torch.stack([(prob.sum(2) * xs).sum(-1), (prob.sum(3) * ys).sum(-1)], -1)


class Fusion(nn.Module):
    """Fuse the 3D branch's features with the perspective branch's.

    Convention (``mode``)::

        "gate":      g = σ(W_g · f_pp + b_g)  (FC fc_dim → 1, one scalar per RoI);  f = f_3d + g · f_pp
        "hard_gate": g = 1[σ(·) > ½] forward, ∂σ(·) backward (straight-through);    f = f_3d + g · f_pp
        "sum":       f = f_3d + f_pp
        "none":      f = f_3d

    Forward:
        f_3d (Tensor[N, D]), f_pp (Tensor[N, D] or None) → (f Tensor[N, D], g Tensor[N] or None).
    """

    def __init__(self, mode: str, dim: int) -> None:
        super().__init__()
        if mode not in ("gate", "hard_gate", "sum", "none"):
            raise ValueError(f"Fusion mode {mode!r}; expected 'gate', 'hard_gate', 'sum' or 'none'")
        self.mode = mode
        self.gate = nn.Linear(dim, 1) if mode in ("gate", "hard_gate") else None

    def forward(self, f_3d: Tensor, f_pp: Tensor | None) -> tuple[Tensor, Tensor | None]:
        if self.mode == "none":
            return f_3d, None
        if f_pp is None:
            raise ValueError(f"Fusion mode {self.mode!r} needs perspective features; got None")
        if self.gate is None:
            return f_3d + f_pp, None
        g = torch.sigmoid(self.gate(f_pp))[:, 0]
        if self.mode == "hard_gate":
            g = _StraightThroughStep.apply(g)
        return f_3d + g[:, None] * f_pp, g


class _StraightThroughStep(torch.autograd.Function):
    """``1[g > ½]`` forward (exactly 0 or 1), identity gradient backward."""

    @staticmethod
    def forward(ctx, g: Tensor) -> Tensor:  # type: ignore[override]
        return (g > 0.5).to(g.dtype)

    @staticmethod
    def backward(ctx, grad: Tensor) -> Tensor:  # type: ignore[override]
        return grad


class Box3dPredictor(nn.Module):
    """Class-specific 3D outputs: distance and yaw bins + residuals, log-size, (S1) centre offset.

    Forward:
        x (Tensor[N, in_channels]) → dict of
        "dist_logits", "dist_res" (Tensor[N, C, Bd]), "yaw_logits", "yaw_res" (Tensor[N, C, By]),
        "size" (Tensor[N, C, 3], log(size / class mean)), and with ``center_offset``
        "offset" (Tensor[N, C, 2]: projected centre = RoI centre + offset · (w, h)).
    """

    def __init__(self, in_channels: int, num_classes: int, distance_bins: int, yaw_bins: int,
                 *, center_offset: bool) -> None:
        super().__init__()
        self.splits = {"dist_logits": distance_bins, "dist_res": distance_bins, "yaw_logits": yaw_bins,
                       "yaw_res": yaw_bins, "size": 3}
        self.num_classes = num_classes
        self.fc = nn.Linear(in_channels, num_classes * sum(self.splits.values()))
        # A layer of its own, so that the outputs every row shares keep their tensors (ablations start
        # from the full model's weights).
        self.offset = nn.Linear(in_channels, num_classes * 2) if center_offset else None

    def forward(self, x: Tensor) -> dict[str, Tensor]:
        out = self.fc(x).view(x.shape[0], self.num_classes, sum(self.splits.values()))
        result = dict(zip(self.splits, out.split(list(self.splits.values()), dim=-1)))
        if self.offset is not None:
            result["offset"] = self.offset(x).view(x.shape[0], self.num_classes, 2)
        return result


class CameraHead(nn.Module):
    """Camera pitch and roll from the image: top FPN level → global average → FC + ReLU → bins + residuals.

    Forward:
        feature (Tensor[B, C, H, W]) → dict "pitch_logits", "pitch_res" (Tensor[B, Bp]),
        "roll_logits", "roll_res" (Tensor[B, Br]).
    """

    def __init__(self, in_channels: int, fc_dim: int, pitch_bins: int, roll_bins: int) -> None:
        super().__init__()
        self.fc = nn.Sequential(nn.Linear(in_channels, fc_dim), nn.ReLU(inplace=True))
        self.splits = {"pitch_logits": pitch_bins, "pitch_res": pitch_bins,
                       "roll_logits": roll_bins, "roll_res": roll_bins}
        self.out = nn.Linear(fc_dim, sum(self.splits.values()))

    def forward(self, feature: Tensor) -> dict[str, Tensor]:
        out = self.out(self.fc(feature.mean(dim=(2, 3))))
        return dict(zip(self.splits, out.split(list(self.splits.values()), dim=-1)))

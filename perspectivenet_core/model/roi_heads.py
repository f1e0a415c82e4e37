"""PerspectiveNet's RoI heads: torchvision's ``RoIHeads`` plus perspective-point and 3D branches.

Like torchvision's keypoint branch, the extra branches run on the positive sampled
RoIs during training and on the post-processed detections at inference (the predicted
class selects the class-specific outputs). Sampling, 2D losses and detection
post-processing are torchvision's (``select_training_samples``, ``fastrcnn_loss``,
``postprocess_detections``).

Ignored ground truth (``target["ignore"]``) reaches ``select_training_samples`` with
label −1: a proposal whose best match is an ignored object with IoU ≥ 0.5 gets label −1,
which torchvision's sampler skips, so it is neither a positive nor a negative. Proposals
matching ignored objects less well are ordinary negatives.

Convention: all pixel quantities here are in the model's *resized* input; ``cameras``
carry the matching (scaled) K.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn
from torchvision.models.detection.roi_heads import RoIHeads, fastrcnn_loss, keypointrcnn_loss
from torchvision.ops import MultiScaleRoIAlign

import torch.nn.functional as F

from ..geometry import (
    MAX_TURNS, backproject, box_corners, denormalize_points, normalize_points, perspective_points, ray_angle,
)
from ..geometry import relabellings
from . import losses as L
from .coder import BinResidualCoder, decode_size, encode_size
from .config import LossConfig
from .heads import Box3dPredictor, Fusion, HeatmapBranch, TemplatePredictor, mixture_entropy

#: Decoded distances are kept at least this far from the camera centre (metres).
MIN_DISTANCE = 0.05


@dataclass(kw_only=True)
class LossSwitches:
    """Which optional losses the heads compute."""

    use_pp_loss: bool  # L_pp
    use_perspective_loss: bool  # L_p = L_d1 + L_d2 + L_grav (once enabled by set_consistency_losses)
    use_proj_loss: bool  # L_proj (once enabled by set_consistency_losses)
    # (C,) order of symmetry per class: the 3D-side targets take the best labelling; None: fixed order
    symmetry_turns: Tensor | None = None


class PerspectiveRoIHeads(RoIHeads):
    """torchvision ``RoIHeads`` with the perspective-point (template or heatmap) and 3D branches.

    Args (keyword-only): the torchvision box parts (``box_roi_pool``, ``box_head``,
    ``box_predictor`` and sampling / post-processing settings), then
    ``pp_head`` + ``pp_predictor`` (template branch) or ``heatmap_roi_pool`` +
    ``heatmap_branch`` (heatmap branch) or neither (S1); ``box3d_head``,
    ``box3d_predictor``, ``fusion``; coders for distance and yaw; loss weights and switches.
    """

    def __init__(self, *, box_roi_pool: MultiScaleRoIAlign, box_head: nn.Module, box_predictor: nn.Module,
                 fg_iou_thresh: float, bg_iou_thresh: float, batch_size_per_image: int,
                 positive_fraction: float, score_thresh: float, nms_thresh: float, detections_per_img: int,
                 pp_head: nn.Module | None, pp_predictor: TemplatePredictor | None,
                 heatmap_roi_pool: MultiScaleRoIAlign | None, heatmap_branch: HeatmapBranch | None,
                 box3d_head: nn.Module, box3d_predictor: Box3dPredictor, fusion: Fusion,
                 distance_coder: BinResidualCoder, yaw_coder: BinResidualCoder,
                 weights: LossConfig, switches: LossSwitches, yaw_relative_to_ray: bool = False) -> None:
        super().__init__(box_roi_pool, box_head, box_predictor, fg_iou_thresh, bg_iou_thresh,
                         batch_size_per_image, positive_fraction, None, score_thresh, nms_thresh,
                         detections_per_img)
        self.pp_head, self.pp_predictor = pp_head, pp_predictor
        self.heatmap_roi_pool, self.heatmap_branch = heatmap_roi_pool, heatmap_branch
        self.box3d_head, self.box3d_predictor, self.fusion = box3d_head, box3d_predictor, fusion
        self.distance_coder, self.yaw_coder = distance_coder, yaw_coder
        self.yaw_relative_to_ray = yaw_relative_to_ray  # ModelConfig.yaw_frame == "ray"
        self.weights, self.switches = weights, switches
        self.consistency_enabled = False  # set by PerspectiveNet.set_consistency_losses
        self.last_stats: dict[str, float] = {}  # figures of the last forward for the training log (not losses)

    # ---------------------------------------------------------------- branches
    def forward_3d(self, features: dict[str, Tensor], pooled: Tensor, rois: list[Tensor],
                   image_shapes: list[tuple[int, int]], classes: Tensor, K: Tensor, pitch: Tensor,
                   roll: Tensor, mean_sizes: Tensor) -> dict[str, Tensor]:
        """Run the perspective and 3D branches on RoIs and compose their 3D boxes.

        Args:
            pooled (Tensor[N, C_fpn, S, S]): RoIAlign of ``rois`` (all images concatenated).
            rois (list[Tensor[N_i, 4]]): per image, pixels; classes (Tensor[N]): 0-based class index
                selecting the class-specific outputs; K (Tensor[N, 3, 3]), pitch, roll (Tensor[N]):
                each RoI's camera; mean_sizes (Tensor[N, 3]): class mean size of each RoI.

        Returns:
            dict with "points" (Tensor[N, 9, 2] normalised, absent in S1), "heatmaps" (heatmap
            branch), "offset" (S1), "dist_logits"/"dist_res" (N, Bd), "yaw_logits"/"yaw_res" (N, By),
            "size" (N, 3) encoded, "gate" (N, when gated), "points_px" (N, 9, 2; S1: centre only,
            N, 1, 2), "boxes3d" (N, 7) in L.
        """
        boxes = torch.cat(rois) if rois else pooled.new_zeros((0, 4))
        idx = torch.arange(len(classes), device=classes.device)  # (RoI, class) picks the class-specific outputs
        out: dict[str, Tensor] = {}
        f_pp = None
        if self.pp_predictor is not None:
            f_pp = self.pp_head(pooled)
            templates, weights = self.pp_predictor.mixture(f_pp)  # (N, C, K, 9, 2), (N, C, K)
            w_sel = weights[idx, classes]  # the selected class's mixture: (N, K)
            out["points"] = torch.einsum("nk,nkpd->npd", w_sel, templates[idx, classes])  # (N, 9, 2)
            if self.training:  # a training-log figure; inference skips the host sync
                self.last_stats["template_entropy"] = float(mixture_entropy(w_sel.detach()))
        elif self.heatmap_branch is not None:
            ext = [_extend(r) for r in rois]
            logits, points, f_pp = self.heatmap_branch(self.heatmap_roi_pool(features, ext, image_shapes))
            out["heatmaps"], out["points"] = logits, points
        fused, gate = self.fusion(self.box3d_head(pooled), f_pp)
        if gate is not None:
            out["gate"] = gate
        out.update({k: v[idx, classes] for k, v in self.box3d_predictor(fused).items()})
        if "points" in out:
            out["points_px"] = denormalize_points(out["points"], boxes)
            centre_px = out["points_px"][:, 0]
        else:
            centre_px = L.decode_center_offset(out["offset"], boxes)
            out["points_px"] = centre_px[:, None]
        distance = self.distance_coder.decode_logits(out["dist_logits"], out["dist_res"]).clamp_min(MIN_DISTANCE)
        yaw = self.yaw_coder.decode_logits(out["yaw_logits"], out["yaw_res"])
        size = decode_size(out["size"], mean_sizes)
        centre = backproject(centre_px, distance, K, pitch, roll)
        if self.yaw_relative_to_ray:  # the bins hold the yaw relative to the ray through the centre
            yaw = yaw + ray_angle(centre).detach()
        out["boxes3d"] = torch.cat([centre, size, yaw[:, None]], -1)
        return out

    def losses_3d(self, out: dict[str, Tensor], rois: list[Tensor], gt: dict[str, Tensor], K: Tensor,
                  pitch: Tensor, roll: Tensor, mean_sizes: Tensor,
                  heatmap_targets: tuple[list[Tensor], list[Tensor]] | None) -> dict[str, Tensor]:
        """Weighted 3D-side losses of the positive RoIs (keys ``loss_*``); see losses.py."""
        w, boxes = self.weights, (torch.cat(rois) if rois else K.new_zeros((0, 4)))
        gt3d, gt_points = gt["boxes3d"], gt["points"]
        if self.switches.symmetry_turns is not None and len(gt3d):
            gt3d, gt_points = self.best_labelling(out, boxes, gt3d, gt_points, gt["labels"] - 1, mean_sizes)
        dist_bin, dist_res = self.distance_coder.encode(gt3d[:, :3].norm(dim=-1))
        yaw_bin, yaw_res = self.yaw_coder.encode(self._yaw_target(gt3d))
        losses = {
            "loss_dis": w.dis * L.bin_residual_loss(out["dist_logits"], out["dist_res"], dist_bin, dist_res),
            "loss_ori": w.ori * L.bin_residual_loss(out["yaw_logits"], out["yaw_res"], yaw_bin, yaw_res),
            "loss_size": w.size * L.size_loss(out["size"], encode_size(gt3d[:, 3:6], mean_sizes)),
            "loss_box3d": w.box3d * L.corner_loss(out["boxes3d"], gt3d),
        }
        if "offset" in out:
            losses["loss_offset"] = w.offset * L.center_offset_loss(out["offset"], gt_points[:, 0], boxes)
        if self.switches.use_pp_loss and "heatmaps" in out:
            ext, kps = heatmap_targets
            matched = [torch.arange(len(k), device=boxes.device) for k in kps]
            loss = keypointrcnn_loss(out["heatmaps"], ext, kps, matched)
            losses["loss_pp"] = w.pp * loss
        elif self.switches.use_pp_loss and "points" in out:
            target = normalize_points(gt_points, boxes)
            losses["loss_pp"] = w.pp * L.perspective_point_loss(out["points"], target)
        if self.consistency_enabled and self.switches.use_perspective_loss and "points" in out:
            d1, d2, grav = L.perspective_consistency_losses(out["points"], boxes, K, pitch, roll)
            losses.update(loss_d1=w.d1 * d1, loss_d2=w.d2 * d2, loss_grav=w.grav * grav)
        if self.consistency_enabled and self.switches.use_proj_loss:
            losses["loss_proj"] = w.proj * L.projection_loss(out["boxes3d"], gt_points, boxes, K, pitch, roll)
        return losses

    def _yaw_target(self, gt3d: Tensor) -> Tensor:
        """The value the yaw bins learn for GT boxes (Tensor[N, 7] in L): their yaw, or relative to their ray."""
        return gt3d[:, 6] - ray_angle(gt3d[:, :3]) if self.yaw_relative_to_ray else gt3d[:, 6]

    @torch.no_grad()
    def best_labelling(self, out: dict[str, Tensor], boxes: Tensor, gt3d: Tensor, gt_points: Tensor,
                       classes: Tensor, mean_sizes: Tensor) -> tuple[Tensor, Tensor]:
        """Each RoI's GT in the equivalent labelling (geometry.symmetry) its predictions fit best.

        The choice minimises the weighted sum of the labelling-dependent losses of that RoI
        (L_pp, L_ori, L_size, L_box3d), so every loss then sees one consistent labelling and
        is the minimum over the equivalent ones. Classes of symmetry 1 keep their labelling.

        Args:
            out: :meth:`forward_3d`'s outputs; boxes (Tensor[N, 4]) RoIs; gt3d (Tensor[N, 7]);
            gt_points (Tensor[N, 9, 2]) pixels; classes (Tensor[N]) 0-based; mean_sizes (Tensor[N, 3]).

        Returns:
            (Tensor[N, 7], Tensor[N, 9, 2]) the chosen labelling of each RoI's GT.
        """
        w, R, n = self.weights, MAX_TURNS, len(gt3d)
        turns = self.switches.symmetry_turns.to(classes.device)[classes]
        cand3d, cand_pts = relabellings(gt3d, gt_points, turns)  # (N, R, 7), (N, R, 9, 2)
        flat3d = cand3d.reshape(n * R, 7)
        rep = lambda t: t.repeat_interleave(R, 0)  # noqa: E731  per-RoI outputs for each labelling
        cost = torch.zeros(n * R, device=gt3d.device, dtype=gt3d.dtype)
        if "points" in out:
            target = L._bounded(normalize_points(cand_pts.reshape(n * R, 9, 2), rep(boxes)))
            cost += w.pp * (L._bounded(rep(out["points"])) - target).square().mean((1, 2))
        yaw_bin, yaw_res = self.yaw_coder.encode(self._yaw_target(flat3d))
        r = rep(out["yaw_res"]).gather(1, yaw_bin[:, None])[:, 0]
        cost += w.ori * (F.cross_entropy(rep(out["yaw_logits"]), yaw_bin, reduction="none")
                         + F.smooth_l1_loss(r, yaw_res, beta=L.SMOOTH_L1_BETA, reduction="none"))
        size_target = encode_size(flat3d[:, 3:6], rep(mean_sizes))
        cost += w.size * F.smooth_l1_loss(rep(out["size"]), size_target, beta=L.SMOOTH_L1_BETA,
                                          reduction="none").mean(1)
        cost += w.box3d * F.smooth_l1_loss(box_corners(rep(out["boxes3d"])), box_corners(flat3d),
                                           beta=L.SMOOTH_L1_BETA, reduction="none").mean((1, 2))
        best = torch.nan_to_num(cost, nan=float("inf")).view(n, R).argmin(1)
        idx = torch.arange(n, device=best.device)
        return cand3d[idx, best], cand_pts[idx, best]

    def _forward_train_3d(self, features: dict[str, Tensor], pooled: Tensor, proposals: list[Tensor],
                          matched_idxs: list[Tensor], labels: list[Tensor], image_shapes: list[tuple[int, int]],
                          targets: list[dict[str, Tensor]], cameras: list[dict[str, Tensor]],
                          class_mean_sizes: Tensor) -> dict[str, Tensor]:
        """Perspective and 3D branches on the positive sampled RoIs (their pooled features reused)."""
        pos = [torch.where(lab > 0)[0] for lab in labels]
        offsets = torch.cumsum(torch.tensor([0] + [len(p) for p in proposals[:-1]]), 0).tolist()
        flat = torch.cat([p + o for p, o in zip(pos, offsets)])
        rois = [p[i] for p, i in zip(proposals, pos)]
        gt_idx = [m[i] for m, i in zip(matched_idxs, pos)]
        gt = {k: torch.cat([t[k][g] for t, g in zip(targets, gt_idx)]) for k in ("boxes3d", "points", "labels")}
        K, pitch, roll = _per_roi(cameras, [len(r) for r in rois], pooled)
        classes = gt["labels"] - 1
        mean_sizes = class_mean_sizes[classes]
        out = self.forward_3d(features, pooled[flat], rois, image_shapes, classes, K, pitch, roll, mean_sizes)
        heatmap_targets = None
        if self.heatmap_branch is not None:  # keypointrcnn_loss targets: (x, y, visible) in the extended RoI
            far = -1e6  # NaN / inf points land outside every map, so keypoints_to_heatmap marks them invalid
            kps = [torch.cat([torch.nan_to_num(t["points"][g], nan=far, posinf=far, neginf=far),
                              torch.ones_like(t["points"][g][..., :1])], -1) for t, g in zip(targets, gt_idx)]
            heatmap_targets = ([_extend(r) for r in rois], kps)
        return self.losses_3d(out, rois, gt, K, pitch, roll, mean_sizes, heatmap_targets)

    # ---------------------------------------------------------------- forward
    def forward(self, features: dict[str, Tensor], proposals: list[Tensor], image_shapes: list[tuple[int, int]],
                targets: list[dict[str, Tensor]] | None = None, cameras: list[dict[str, Tensor]] | None = None,
                class_mean_sizes: Tensor | None = None) -> tuple[list[dict[str, Tensor]], dict[str, Tensor]]:
        """Detections (eval) or losses (training) of the RoI heads for the proposals.

        Args:
            features (dict[str, Tensor]): FPN levels; proposals (list[Tensor[N_i, 4]]);
            image_shapes (list[(H, W)]) of the resized images;
            targets (list[dict]): training targets in resized pixels ("boxes", "labels" with −1 for
                ignored objects, "boxes3d", "points");
            cameras (list[dict]): per image "K" (3, 3) scaled to the resized image, "pitch", "roll" ();
            class_mean_sizes (Tensor[C, 3]).

        Returns:
            (detections: list of dicts "boxes", "labels", "scores", "points" (N, 9, 2), "boxes3d" (N, 7)
            in resized pixels / L; losses: dict ``loss_*``).
        """
        if cameras is None or class_mean_sizes is None:
            raise ValueError("PerspectiveRoIHeads.forward needs cameras and class_mean_sizes")
        if self.training:
            if targets is None:
                raise ValueError("PerspectiveRoIHeads in training mode needs targets")
            proposals, matched_idxs, labels, regression_targets = self.select_training_samples(proposals, targets)
        pooled = self.box_roi_pool(features, proposals, image_shapes)
        class_logits, box_regression = self.box_predictor(self.box_head(pooled))

        if self.training:
            loss_cls, loss_box2d = fastrcnn_loss(class_logits, box_regression, labels, regression_targets)
            losses = {"loss_cls": self.weights.cls * loss_cls, "loss_box2d": self.weights.box2d * loss_box2d}
            losses.update(self._forward_train_3d(features, pooled, proposals, matched_idxs, labels, image_shapes,
                                                 targets, cameras, class_mean_sizes))
            return [], losses

        boxes, scores, labels = self.postprocess_detections(class_logits, box_regression, proposals, image_shapes)
        pooled = self.box_roi_pool(features, boxes, image_shapes)
        K, pitch, roll = _per_roi(cameras, [len(b) for b in boxes], pooled)
        classes = torch.cat(labels) - 1
        out = self.forward_3d(features, pooled, boxes, image_shapes, classes, K, pitch, roll,
                              class_mean_sizes[classes])
        counts = [len(b) for b in boxes]
        # S1 has no perspective branch: its points are the projection of its 3D box.
        points = out["points_px"] if "points" in out else perspective_points(out["boxes3d"], K, pitch, roll)
        result = [
            {"boxes": b, "labels": lab, "scores": s, "points": p, "boxes3d": b3}
            for b, lab, s, p, b3 in zip(boxes, labels, scores, points.split(counts), out["boxes3d"].split(counts))
        ]
        return result, {}


def _extend(rois: Tensor) -> Tensor:
    """Extended (doubled) boxes ``(x1 − w/2, y1 − h/2, x2 + w/2, y2 + h/2)``, Tensor[N, 4]."""
    wh = rois[:, 2:] - rois[:, :2]
    return torch.cat([rois[:, :2] - wh / 2, rois[:, 2:] + wh / 2], -1)


def _per_roi(cameras: list[dict[str, Tensor]], counts: list[int], like: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Each image's camera repeated for its RoIs: K (N, 3, 3), pitch (N), roll (N)."""
    def rep(key: str, shape: tuple[int, ...]) -> Tensor:
        parts = [c[key].to(like).reshape(1, *shape).expand(n, *shape) for c, n in zip(cameras, counts)]
        return torch.cat(parts) if parts else like.new_zeros((0, *shape))

    return rep("K", (3, 3)), rep("pitch", ()), rep("roll", ())

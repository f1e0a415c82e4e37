"""The PerspectiveNet module (torchvision ``GeneralizedRCNN`` shape) and ``build_model``.

Convention: inputs and outputs are in the *input* image's pixels (pixel centres at
integers). The model resizes each image internally (torchvision
``GeneralizedRCNNTransform``) by ``(sx, sy)`` = new size / old size and maps every pixel
quantity with ``u' = sx·(u + ½) − ½`` (``geometry.scale_points``) and K with
``geometry.scale_intrinsics``; outputs are mapped back with the inverse. 3D boxes are
in the level frame L, metres.
"""
from __future__ import annotations

import torch
from torch import Tensor, nn
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.image_list import ImageList
from torchvision.models.detection.rpn import RegionProposalNetwork, RPNHead
from torchvision.models.detection.transform import GeneralizedRCNNTransform
from torchvision.ops import MultiScaleRoIAlign, box_iou

from ..categories import CLASSES, symmetry_turns, typical_extents
from ..geometry import scale_intrinsics, scale_points
from . import losses as L
from .backbone import build_backbone
from .coder import BinResidualCoder
from .config import LossConfig, ModelConfig
from .heads import Box3dPredictor, CameraHead, Fusion, HeatmapBranch, TemplatePredictor
from .roi_heads import LossSwitches, PerspectiveRoIHeads
from .trunk_features import TrunkFeatures

#: Target keys the training forward reads (SceneDataset's layout).
TARGET_KEYS = ("boxes", "labels", "boxes3d", "points", "K", "pitch", "roll", "ignore")


class ResizeTransform(GeneralizedRCNNTransform):
    """torchvision's transform whose ``min_size`` may also be set to a plain int (e.g. ``= 480``).

    torchvision keeps ``min_size`` as a tuple (training picks one at random, eval uses the
    last); an int assigned after build is wrapped into a 1-tuple.
    """

    @property
    def min_size(self) -> tuple[int, ...]:
        return self._min_size

    @min_size.setter
    def min_size(self, value: int | tuple[int, ...]) -> None:
        sizes = (value,) if isinstance(value, (int, float)) else tuple(value)
        if not sizes or min(sizes) < 1:
            raise ValueError(f"transform.min_size must be a positive int or tuple of them; got {value!r}")
        self._min_size = tuple(int(s) for s in sizes)


class IgnoreAwareRPN(RegionProposalNetwork):
    """torchvision RPN whose anchors overlapping ignored objects are neither positive nor negative.

    Targets may carry "ignore_boxes" (Tensor[M, 4]); background anchors whose IoU with one of
    them reaches the RPN's background threshold get label −1 (skipped by the sampler).
    """

    def assign_targets_to_anchors(self, anchors: list[Tensor], targets: list[dict[str, Tensor]]
                                  ) -> tuple[list[Tensor], list[Tensor]]:
        labels, matched = super().assign_targets_to_anchors(anchors, targets)
        for lab, anc, t in zip(labels, anchors, targets):
            ign = t.get("ignore_boxes")
            if ign is not None and len(ign):
                near = box_iou(ign, anc).amax(0) >= self.proposal_matcher.low_threshold
                lab[(lab == 0) & near] = -1.0
        return labels, matched


class PerspectiveNet(nn.Module):
    """Two-stage 3D detector: backbone → RPN → RoI heads (2D, perspective points, 3D) [+ camera head].

    Args (keyword-only): ``transform``, ``backbone``, ``rpn``, ``roi_heads`` (torchvision-style
    stages), ``camera_head`` (or None), ``class_mean_sizes`` (Tensor[C, 3], stored as a buffer),
    ``pitch_coder`` / ``roll_coder`` (camera bins), ``camera_weight`` (loss weight of the camera head).
    """

    def __init__(self, *, transform: GeneralizedRCNNTransform, backbone: nn.Module, rpn: RegionProposalNetwork,
                 roi_heads: PerspectiveRoIHeads, camera_head: CameraHead | None, class_mean_sizes: Tensor,
                 pitch_coder: BinResidualCoder, roll_coder: BinResidualCoder, camera_weight: float) -> None:
        super().__init__()
        self.transform, self.backbone, self.rpn, self.roi_heads = transform, backbone, rpn, roi_heads
        self.camera_head = camera_head
        self.pitch_coder, self.roll_coder, self.camera_weight = pitch_coder, roll_coder, camera_weight
        self.register_buffer("class_mean_sizes", class_mean_sizes.to(torch.float32).clone())

    def set_consistency_losses(self, enabled: bool) -> None:
        """Switch L_p (L_d1, L_d2, L_grav) and L_proj on or off (the engine: on after the 2nd LR decay).

        Not stored in the state dict. Enable them once L_pp has trained: on a freshly initialised
        branch they slow L_pp down (a one-image overfit: L_pp 0.026 vs 0.006 after 60 steps).
        """
        self.roi_heads.consistency_enabled = bool(enabled)

    def forward(self, images: list[Tensor] | TrunkFeatures, targets: list[dict[str, Tensor]] | None = None,
                cameras: list[dict[str, Tensor | None]] | None = None):
        """Losses (training) or detections (eval) of a batch of images.

        Args:
            images (list[Tensor[3, H, W]]): float in [0, 1]; or, for a model with a frozen trunk, the
                trunk's outputs of those images (:class:`TrunkFeatures`, e.g. from a feature cache):
                the rest of the network then runs as it would after its transform and trunk.
            targets (list[dict]): training only; SceneDataset keys ("boxes" (N, 4) px, "labels" (N) 1..C,
                "boxes3d" (N, 7) L, "points" (N, 9, 2) px, "K" (3, 3), "pitch", "roll" (), "ignore" (N)).
            cameras (list[dict]): eval only; per image "K" (3, 3) and "pitch" / "roll" (Tensor () or None:
                None uses the camera head's estimate).

        Returns:
            training: dict of weighted losses ``loss_*``; eval: per image dict "boxes" (N, 4), "labels" (N),
            "scores" (N), "points" (N, 9, 2) px of the input image, "boxes3d" (N, 7) in L, "pitch", "roll" ().
        """
        if isinstance(images, TrunkFeatures):
            image_list, sizes, trunk = self._cached_inputs(images)
        elif isinstance(images, (list, tuple)) and all(isinstance(i, Tensor) and i.dim() == 3 for i in images):
            sizes = [tuple(img.shape[-2:]) for img in images]
            image_list, _ = self.transform(list(images))
            trunk = None
        else:
            raise ValueError("PerspectiveNet expects images as a list of Tensor[3, H, W] or TrunkFeatures")
        scales = [(new[1] / old[1], new[0] / old[0]) for new, old in zip(image_list.image_sizes, sizes)]
        if self.training:
            if targets is None or len(targets) != len(images):
                raise ValueError(f"PerspectiveNet in training mode needs one target per image; got "
                                 f"{None if targets is None else len(targets)} for {len(images)} images")
            targets, rpn_targets, cams = self._prepare_targets(targets, scales)
        else:
            if cameras is None or len(cameras) != len(images):
                raise ValueError(f"PerspectiveNet in eval mode needs one camera dict per image; got "
                                 f"{None if cameras is None else len(cameras)} for {len(images)} images")
            cams, rpn_targets = [], None
            for i, (c, (sx, sy)) in enumerate(zip(cameras, scales)):
                if "K" not in c or tuple(c["K"].shape) != (3, 3):
                    raise ValueError(f"cameras[{i}]['K'] must be Tensor[3, 3]; got {c.get('K')!r}")
                cams.append({"K": scale_intrinsics(c["K"].to(torch.float32), sx, sy),
                             "pitch": c.get("pitch"), "roll": c.get("roll")})

        features = self.backbone(image_list.tensors) if trunk is None else self.backbone.from_trunk_features(trunk)
        losses: dict[str, Tensor] = {}
        if self.camera_head is not None:
            cam_out = self.camera_head(features["pool"])
            if self.training:
                losses.update(self._camera_losses(cam_out, cams))
            else:
                pitch = self.pitch_coder.decode_logits(cam_out["pitch_logits"], cam_out["pitch_res"])
                roll = self.roll_coder.decode_logits(cam_out["roll_logits"], cam_out["roll_res"])
                for i, c in enumerate(cams):
                    c["pitch"] = pitch[i] if c["pitch"] is None else c["pitch"]
                    c["roll"] = roll[i] if c["roll"] is None else c["roll"]
        for i, c in enumerate(cams):
            for key in ("pitch", "roll"):
                if c[key] is None:
                    raise ValueError(f"cameras[{i}]['{key}'] is None and the model has no camera head "
                                     "(ModelConfig.camera_head=False): pass the camera's pitch and roll")
                c[key] = torch.as_tensor(c[key], dtype=torch.float32, device=image_list.tensors.device).reshape(())

        proposals, rpn_losses = self.rpn(image_list, features, rpn_targets)
        detections, roi_losses = self.roi_heads(features, proposals, image_list.image_sizes, targets, cams,
                                                self.class_mean_sizes)
        if self.training:
            w: LossConfig = self.roi_heads.weights
            losses.update(loss_objectness=w.objectness * rpn_losses["loss_objectness"],
                          loss_rpn_box_reg=w.rpn_box_reg * rpn_losses["loss_rpn_box_reg"], **roi_losses)
            return losses
        for det, c, (sx, sy) in zip(detections, cams, scales):
            det["boxes"] = scale_points(det["boxes"], 1 / sx, 1 / sy)
            det["points"] = scale_points(det["points"], 1 / sx, 1 / sy)
            det["pitch"], det["roll"] = c["pitch"].detach(), c["roll"].detach()
        return detections

    def _cached_inputs(self, feats: TrunkFeatures) -> tuple[ImageList, list[tuple[int, int]], list[Tensor]]:
        """What the transform and the trunk would have given: an ImageList of the padded size, sizes, maps."""
        if not callable(getattr(self.backbone, "from_trunk_features", None)):
            raise ValueError(f"TrunkFeatures input needs a trunk + FPN backbone (EfficientNet-Lite); "
                             f"this model's backbone is {type(self.backbone).__name__}")
        n = len(feats)
        # The RPN's anchors read only the padded batch's shape, dtype and device: no pixels are needed.
        shell = feats.levels[0].new_empty((n, 3, *feats.padded_size))
        return ImageList(shell, [tuple(feats.resized_size)] * n), [tuple(feats.image_size)] * n, feats.levels

    def _prepare_targets(self, targets: list[dict[str, Tensor]], scales: list[tuple[float, float]]):
        """Targets in resized pixels (ignored objects labelled −1), RPN targets and cameras."""
        out, rpn, cams = [], [], []
        for i, (t, (sx, sy)) in enumerate(zip(targets, scales)):
            missing = [k for k in TARGET_KEYS if k not in t]
            if missing:
                raise ValueError(f"targets[{i}] lacks keys {missing} (has {sorted(t)})")
            ignore = t["ignore"].to(torch.bool)
            boxes = scale_points(t["boxes"].to(torch.float32), sx, sy)
            bad = ((boxes[:, 2:] <= boxes[:, :2]).any(1) & ~ignore).nonzero()
            if len(bad):
                raise ValueError(f"targets[{i}]['boxes'][{int(bad[0])}] = {t['boxes'][int(bad[0])].tolist()} "
                                 "has no positive width and height")
            labels = t["labels"].to(torch.int64)
            if len(labels) and (labels.min() < 1 or labels.max() > len(self.class_mean_sizes)):
                raise ValueError(f"targets[{i}]['labels'] must be in 1..{len(self.class_mean_sizes)}; "
                                 f"got {labels.tolist()}")
            out.append({"boxes": boxes, "labels": torch.where(ignore, -1, labels),
                        "boxes3d": t["boxes3d"].to(torch.float32),
                        "points": scale_points(t["points"].to(torch.float32), sx, sy)})
            rpn.append({"boxes": boxes[~ignore], "ignore_boxes": boxes[ignore]})
            cams.append({"K": scale_intrinsics(t["K"].to(torch.float32), sx, sy),
                         "pitch": t["pitch"], "roll": t["roll"]})
        return out, rpn, cams

    def _camera_losses(self, cam_out: dict[str, Tensor], cams: list[dict[str, Tensor]]) -> dict[str, Tensor]:
        pitch = torch.stack([torch.as_tensor(c["pitch"], dtype=torch.float32).reshape(()) for c in cams])
        roll = torch.stack([torch.as_tensor(c["roll"], dtype=torch.float32).reshape(()) for c in cams])
        pitch, roll = pitch.to(cam_out["pitch_logits"].device), roll.to(cam_out["pitch_logits"].device)
        pb, pr = self.pitch_coder.encode(pitch)
        rb, rr = self.roll_coder.encode(roll)
        return {
            "loss_cam_pitch": self.camera_weight * L.bin_residual_loss(cam_out["pitch_logits"], cam_out["pitch_res"],
                                                                       pb, pr),
            "loss_cam_roll": self.camera_weight * L.bin_residual_loss(cam_out["roll_logits"], cam_out["roll_res"],
                                                                      rb, rr),
        }


def build_model(cfg: ModelConfig, class_mean_sizes: Tensor | None = None, *,
                load_backbone_weights: bool = True) -> PerspectiveNet:
    """Build a randomly initialised PerspectiveNet (trunk optionally from ``cfg.backbone_weights``).

    Args:
        cfg: the configuration.
        class_mean_sizes (Tensor[C, 3] or array or None): mean (dx, dy, dz) per class from the
            training annotations (``data.dataset.class_mean_sizes``); None → ``categories.typical_extents()``.
        load_backbone_weights: read ``cfg.backbone_weights`` (pass False when a checkpoint's state
            dict is loaded next: the file named at training time need not exist any more).
    """
    if class_mean_sizes is None:
        class_mean_sizes = torch.as_tensor(typical_extents(), dtype=torch.float32)
    class_mean_sizes = torch.as_tensor(class_mean_sizes, dtype=torch.float32)
    if tuple(class_mean_sizes.shape) != (cfg.num_classes, 3):
        raise ValueError(f"class_mean_sizes must have shape ({cfg.num_classes}, 3) for num_classes="
                         f"{cfg.num_classes}; got {tuple(class_mean_sizes.shape)}")
    backbone, anchors, names = build_backbone(cfg, load_weights=load_backbone_weights)
    ch, S, D, C = cfg.fpn_channels, cfg.roi_size, cfg.fc_dim, cfg.num_classes
    rpn = IgnoreAwareRPN(
        anchor_generator=anchors, head=RPNHead(ch, anchors.num_anchors_per_location()[0]),
        fg_iou_thresh=cfg.rpn_fg_iou_thresh, bg_iou_thresh=cfg.rpn_bg_iou_thresh,
        batch_size_per_image=cfg.rpn_batch_size_per_image, positive_fraction=cfg.rpn_positive_fraction,
        pre_nms_top_n=dict(training=cfg.rpn_pre_nms_top_n_train, testing=cfg.rpn_pre_nms_top_n_test),
        post_nms_top_n=dict(training=cfg.rpn_post_nms_top_n_train, testing=cfg.rpn_post_nms_top_n_test),
        nms_thresh=cfg.rpn_nms_thresh,
    )
    pool = MultiScaleRoIAlign(names, S, cfg.sampling_ratio)
    template = cfg.pp_branch == "template"
    heatmap = cfg.pp_branch == "heatmap"
    roi_heads = PerspectiveRoIHeads(
        box_roi_pool=pool, box_head=TwoMLPHead(ch * S * S, D), box_predictor=FastRCNNPredictor(D, C + 1),
        fg_iou_thresh=cfg.box_fg_iou_thresh, bg_iou_thresh=cfg.box_bg_iou_thresh,
        batch_size_per_image=cfg.box_batch_size_per_image, positive_fraction=cfg.box_positive_fraction,
        score_thresh=cfg.box_score_thresh, nms_thresh=cfg.box_nms_thresh,
        detections_per_img=cfg.box_detections_per_img,
        pp_head=TwoMLPHead(ch * S * S, D) if template else None,
        pp_predictor=TemplatePredictor(D, C, cfg.num_templates, cfg.template_range) if template else None,
        heatmap_roi_pool=MultiScaleRoIAlign(names, cfg.heatmap_roi_size, cfg.sampling_ratio) if heatmap else None,
        heatmap_branch=HeatmapBranch(ch, cfg.heatmap_conv_dims, D) if heatmap else None,
        box3d_head=TwoMLPHead(ch * S * S, D),
        box3d_predictor=Box3dPredictor(D, C, cfg.distance_bins, cfg.yaw_bins, center_offset=cfg.pp_branch == "none"),
        fusion=Fusion(cfg.fusion, D),
        distance_coder=BinResidualCoder(*cfg.distance_range, cfg.distance_bins),
        yaw_coder=BinResidualCoder(-torch.pi, torch.pi, cfg.yaw_bins, periodic=True),
        yaw_relative_to_ray=cfg.yaw_frame == "ray",
        weights=cfg.loss,
        switches=LossSwitches(use_pp_loss=cfg.use_pp_loss, use_perspective_loss=cfg.use_perspective_loss,
                              use_proj_loss=cfg.use_proj_loss,
                              symmetry_turns=_symmetry_turns(cfg) if cfg.symmetry_aware else None),
    )
    transform = ResizeTransform(cfg.min_size, cfg.max_size, list(cfg.image_mean), list(cfg.image_std))
    return PerspectiveNet(
        transform=transform, backbone=backbone, rpn=rpn, roi_heads=roi_heads,
        camera_head=CameraHead(ch, D, cfg.pitch_bins, cfg.roll_bins) if cfg.camera_head else None,
        class_mean_sizes=class_mean_sizes, pitch_coder=BinResidualCoder(*cfg.pitch_range, cfg.pitch_bins),
        roll_coder=BinResidualCoder(*cfg.roll_range, cfg.roll_bins), camera_weight=cfg.loss.cam,
    )


def _symmetry_turns(cfg: ModelConfig) -> Tensor:
    """Per-class order of symmetry (categories.SYMMETRY_TURNS); 1 for every class of a non-standard class list."""
    if cfg.num_classes != len(CLASSES):
        return torch.ones(cfg.num_classes, dtype=torch.int64)
    return torch.as_tensor(symmetry_turns())

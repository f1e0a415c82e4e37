"""Yaw relative to the viewing ray (``ModelConfig.yaw_frame="ray"``): the yaw bins learn what a crop
shows, and the decoded box still carries its yaw in L.

An object turned together with its centre about L's y axis (through the camera) shows the camera
the same side: with ``"ray"`` its orientation target, and so ``loss_ori``, is the same; with
``"camera"`` (the paper's target) it is not.
"""
import math

import pytest
import torch

from perspectivenet_core.categories import CLASS_TO_ID
from perspectivenet_core.geometry import perspective_points, ray_angle
from perspectivenet_core.model import ModelConfig, build_model

from model_scenes import make_target

K = torch.tensor([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
PITCH, ROLL = torch.tensor(0.15), torch.tensor(0.0)
LABEL = torch.tensor([CLASS_TO_ID["chair"] + 1])  # no symmetry: one labelling


def _about_the_camera(box: torch.Tensor, theta: float) -> torch.Tensor:
    """``box`` (Tensor[1, 7] in L) with centre and yaw turned by ``theta`` about L's y axis."""
    c, s = math.cos(theta), math.sin(theta)
    x, z = box[0, 0], box[0, 2]
    out = box.clone()
    out[0, 0], out[0, 2] = c * x + s * z, -s * x + c * z  # R_y(theta) of the centre
    out[0, 6] = box[0, 6] + theta
    return out


def _loss_ori(model, box: torch.Tensor) -> torch.Tensor:
    heads = model.roi_heads
    pts = perspective_points(box, K[None], PITCH[None], ROLL[None])
    roi = torch.tensor([[120.0, 80.0, 200.0, 180.0]])  # the same RoI and features: the same outputs
    torch.manual_seed(1)
    pooled = torch.rand(1, model.backbone.out_channels, 7, 7)
    classes, n = LABEL - 1, torch.ones(1)
    mean = model.class_mean_sizes[classes]
    out = heads.forward_3d({}, pooled, [roi], [(240, 320)], classes, K[None], PITCH * n, ROLL * n, mean)
    losses = heads.losses_3d(out, [roi], {"boxes3d": box, "points": pts, "labels": LABEL}, K[None],
                             PITCH * n, ROLL * n, mean, None)
    return losses["loss_ori"]


@pytest.mark.parametrize("theta", [0.35, -0.5])
def test_the_same_view_from_another_ray_has_the_same_orientation_target(theta):
    box = torch.tensor([[0.0, 0.4, 3.0, 0.5, 0.9, 0.5, 0.7]])
    turned = _about_the_camera(box, theta)
    ray = build_model(ModelConfig.tiny(yaw_frame="ray")).eval()
    torch.testing.assert_close(_loss_ori(ray, box), _loss_ori(ray, turned))
    camera = build_model(ModelConfig.tiny()).eval()
    assert not torch.isclose(_loss_ori(camera, box), _loss_ori(camera, turned), rtol=1e-3)


def test_decoded_yaw_is_the_bins_yaw_plus_the_ray_of_the_decoded_centre():
    model = build_model(ModelConfig.tiny(yaw_frame="ray")).eval()
    heads = model.roi_heads
    torch.manual_seed(2)
    pooled = torch.rand(3, model.backbone.out_channels, 7, 7)
    rois = torch.tensor([[10.0, 60.0, 70.0, 150.0], [200.0, 90.0, 250.0, 160.0], [250.0, 40.0, 310.0, 200.0]])
    classes, n = torch.tensor([0, 3, 5]), torch.ones(3)
    out = heads.forward_3d({}, pooled, [rois], [(240, 320)], classes, K[None].expand(3, 3, 3), PITCH * n,
                           ROLL * n, model.class_mean_sizes[classes])
    boxes = out["boxes3d"]
    bins_yaw = heads.yaw_coder.decode_logits(out["yaw_logits"], out["yaw_res"])
    rays = ray_angle(boxes[:, :3])
    assert rays.abs().min() > 0.05  # RoIs off the optical axis: the test can tell the frames apart
    torch.testing.assert_close(torch.remainder(boxes[:, 6] - rays - bins_yaw + math.pi, 2 * math.pi) - math.pi,
                               torch.zeros(3), atol=1e-5, rtol=0)


def test_ray_angle_follows_the_rotation_convention():
    """R_y(θ)·(0, 0, 1) = (sin θ, 0, cos θ) (docs/design.md): the ray at angle θ."""
    theta = torch.tensor([0.3, -1.2, 2.5])
    centres = torch.stack([2 * torch.sin(theta), torch.full_like(theta, 0.4), 2 * torch.cos(theta)], -1)
    torch.testing.assert_close(ray_angle(centres), theta)


def test_train_step_with_ray_yaw_reaches_the_yaw_bins(images):
    model = build_model(ModelConfig.tiny(yaw_frame="ray")).train()
    losses = model(images, [make_target(), make_target(pitch=0.1)])
    assert torch.isfinite(losses["loss_ori"]) and losses["loss_ori"] > 0
    losses["loss_ori"].backward()
    grads = [p.grad for p in model.roi_heads.box3d_predictor.parameters() if p.grad is not None]
    assert grads and any(g.abs().sum() > 0 for g in grads)


def test_unknown_yaw_frame_is_named():
    with pytest.raises(ValueError, match="yaw_frame"):
        ModelConfig.tiny(yaw_frame="object")

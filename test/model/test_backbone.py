"""Backbones: norms, FPN width, local weight files (never downloaded), input size setter."""
import pytest
import torch
from safetensors.torch import save_file
from torch import nn
from torchvision.models import resnet18
from torchvision.ops.misc import FrozenBatchNorm2d

from perspectivenet_core.model import ModelConfig, build_model
from perspectivenet_core.model.backbone import build_backbone


@pytest.mark.parametrize("norm, kind", [("gn", nn.GroupNorm), ("bn", nn.BatchNorm2d)])
def test_norm_and_fpn_width(norm, kind):
    backbone, anchors, names = build_backbone(ModelConfig.tiny(norm=norm))
    assert isinstance(backbone.body.bn1, kind) and backbone.out_channels == 32
    feats = backbone(torch.rand(1, 3, 64, 64))
    assert list(feats) == names + ["pool"] and all(f.shape[1] == 32 for f in feats.values())
    assert len(anchors.num_anchors_per_location()) == len(feats)


def test_mobilenet_levels():
    backbone, anchors, names = build_backbone(ModelConfig.compact(fpn_channels=16))
    feats = backbone(torch.rand(1, 3, 64, 64))
    assert names == ["0", "1"] and list(feats) == ["0", "1", "pool"]
    assert feats["0"].shape[-1] == 4 and feats["1"].shape[-1] == 2  # strides 16 and 32


def test_local_weights_file(tmp_path):
    ref = resnet18(weights=None)
    path = tmp_path / "resnet18.safetensors"
    save_file({k: v.contiguous() for k, v in ref.state_dict().items()}, str(path))
    for norm in ("bn", "frozen_bn"):
        backbone, _, _ = build_backbone(ModelConfig.tiny(norm=norm, backbone_weights=str(path)))
        torch.testing.assert_close(backbone.body.conv1.weight, ref.conv1.weight)
        torch.testing.assert_close(backbone.body.layer4[1].bn2.running_var, ref.layer4[1].bn2.running_var)
    assert isinstance(backbone.body.bn1, FrozenBatchNorm2d)
    pth = tmp_path / "resnet18.pth"
    torch.save(ref.state_dict(), pth)
    backbone, _, _ = build_backbone(ModelConfig.tiny(norm="bn", backbone_weights=str(pth)))
    torch.testing.assert_close(backbone.body.layer1[0].conv1.weight, ref.layer1[0].conv1.weight)
    with pytest.raises(ValueError, match="resnet18.safetensors"):
        build_backbone(ModelConfig.tiny(norm="gn", backbone_weights=str(path)))  # GN cannot take BN weights
    with pytest.raises(FileNotFoundError, match="missing.pth"):
        build_backbone(ModelConfig.tiny(norm="bn", backbone_weights=str(tmp_path / "missing.pth")))
    # restoring from a checkpoint: the training-time file need not exist
    model = build_model(ModelConfig.tiny(norm="bn", backbone_weights=str(tmp_path / "gone.pth")),
                        load_backbone_weights=False)
    assert model.class_mean_sizes.shape == (30, 3)


def test_input_size_and_postprocessing_knobs_settable():
    model = build_model(ModelConfig.tiny()).eval()
    model.transform.min_size = 96
    assert model.transform.min_size == (96,)
    model.roi_heads.score_thresh, model.roi_heads.nms_thresh, model.roi_heads.detections_per_img = 1.0, 0.3, 5
    K = torch.tensor([[100.0, 0, 63.5], [0, 100.0, 63.5], [0, 0, 1]])
    with torch.no_grad():
        out = model([torch.rand(3, 128, 128)], cameras=[{"K": K, "pitch": torch.tensor(0.1), "roll": torch.tensor(0.0)}])
    det = out[0]  # score threshold 1: no detections, shapes still right
    assert det["boxes"].shape == (0, 4) and det["points"].shape == (0, 9, 2) and det["boxes3d"].shape == (0, 7)
    with pytest.raises(ValueError, match="min_size"):
        model.transform.min_size = 0
    with pytest.raises(ValueError, match="class_mean_sizes"):
        build_model(ModelConfig.tiny(), torch.ones(29, 3))

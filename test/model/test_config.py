"""ModelConfig: presets, JSON round trip, contradictions, ablation rows."""
import json

import pytest

from perspectivenet_core.model import ABLATIONS, LossConfig, ModelConfig, ablation


@pytest.mark.parametrize("preset", [ModelConfig.paper, ModelConfig.compact, ModelConfig.tiny])
def test_json_round_trip(preset):
    cfg = preset(camera_head=True, loss=LossConfig(pp=2.5))
    again = ModelConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert again == cfg
    assert isinstance(again.anchor_sizes, tuple) and again.loss.pp == 2.5


def test_paper_preset_is_the_papers_network():
    cfg = ModelConfig.paper()
    assert (cfg.backbone, cfg.min_size, cfg.max_size, cfg.fc_dim, cfg.fpn_channels) == ("resnet50", 800, 1333, 1024, 256)
    assert cfg.num_classes == 30 and cfg.box_positive_fraction == 0.25 and cfg.box_fg_iou_thresh == 0.5


def test_keyword_only():
    with pytest.raises(TypeError):
        ModelConfig(30)  # noqa


def test_unknown_keys_named():
    with pytest.raises(ValueError, match="bogus"):
        ModelConfig.from_dict({**ModelConfig.tiny().to_dict(), "bogus": 1})
    with pytest.raises(ValueError, match="nope"):
        ModelConfig.from_dict({**ModelConfig.tiny().to_dict(), "loss": {"nope": 1.0}})


@pytest.mark.parametrize("kwargs, names", [
    (dict(pp_branch="none"), ("pp_branch", "fusion")),
    (dict(pp_branch="none", fusion="none"), ("pp_branch", "use_pp_loss")),
    (dict(pp_branch="none", fusion="none", use_pp_loss=False), ("pp_branch", "use_consistency_loss")),
    (dict(norm="frozen_bn"), ("frozen_bn", "backbone_weights")),
    (dict(fusion="max"), ("fusion",)),
    (dict(distance_range=(5.0, 1.0)), ("distance_range",)),
])
def test_contradictions_raise_naming_options(kwargs, names):
    with pytest.raises(ValueError) as err:
        ModelConfig.tiny(**kwargs)
    for name in names:
        assert name in str(err.value)


def test_ablation_rows():
    base = ModelConfig.tiny()
    rows = {name: ablation(name, base) for name in ABLATIONS}
    assert rows["S1"].pp_branch == "none" and rows["S1"].fusion == "none"
    assert rows["S2"].fusion == "sum" and rows["S3"].fusion == "hard_gate"
    assert not rows["S4"].use_pp_loss and rows["S4"].use_consistency_loss
    assert rows["S5"].use_pp_loss and not rows["S5"].use_consistency_loss
    assert not rows["S6"].use_pp_loss and not rows["S6"].use_consistency_loss
    assert all(r.fc_dim == base.fc_dim for r in rows.values())
    with pytest.raises(ValueError, match="S7"):
        ablation("S7")

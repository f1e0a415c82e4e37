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
    assert (cfg.backbone, cfg.min_size, cfg.max_size, cfg.fc_dim, cfg.fpn_channels) == ("resnet50", 800, 1333,
                                                                                        1024, 256)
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
    (dict(pp_branch="none", fusion="none", use_pp_loss=False), ("pp_branch", "use_perspective_loss")),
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
    """The paper's wording: each row differs from the full model in exactly its part."""
    base = ModelConfig.tiny()
    rows = {name: ablation(name, base) for name in ABLATIONS}
    no_branch = dict(pp_branch="none", fusion="none", use_pp_loss=False, use_perspective_loss=False)
    expected = {
        "S1": no_branch,  # no branch, no points to supervise; L_proj stays
        "S2": dict(fusion="sum"),
        "S3": dict(fusion="hard_gate"),
        "S4": dict(use_perspective_loss=False),  # L_p only; L_pp stays
        "S5": dict(use_proj_loss=False),  # L_proj only; L_p stays
        "S6": {**no_branch, "use_proj_loss": False},
    }
    full = base.to_dict()
    for name, row in rows.items():
        changed = {k: v for k, v in row.to_dict().items() if v != full[k]}
        assert changed == expected[name], name
    assert rows["S1"].use_proj_loss and rows["S4"].use_pp_loss and rows["S5"].use_perspective_loss


def test_checkpoints_with_one_consistency_switch_still_load():
    """Before L_p and L_proj had a switch each, configs had use_consistency_loss for both."""
    for value in (True, False):
        old = {k: v for k, v in ModelConfig.tiny().to_dict().items()
               if k not in ("use_perspective_loss", "use_proj_loss")}
        cfg = ModelConfig.from_dict({**old, "use_consistency_loss": value})
        assert cfg.use_perspective_loss is value and cfg.use_proj_loss is value
    assert "use_consistency_loss" not in ModelConfig.tiny().to_dict()
    with pytest.raises(ValueError, match="S7"):
        ablation("S7")

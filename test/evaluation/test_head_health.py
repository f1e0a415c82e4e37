"""Head health (evaluation/head_health.py): rank, dead units, probes, on real small models and data."""
from __future__ import annotations

import math

import pytest
import torch

from perspectivenet_core.data.dataset import SceneDataset
from perspectivenet_core.data.synth import SynthConfig, generate
from perspectivenet_core.evaluation.head_health import (HEADS, dead_share, effective_rank, linear_probe,
                                                        markdown_table, measure)
from perspectivenet_core.model import ModelConfig, build_model


def test_effective_rank_and_dead_units():
    torch.manual_seed(0)
    assert effective_rank(torch.randn(400, 8)) > 7.5  # isotropic: nearly full
    assert effective_rank(torch.randn(400, 1) @ torch.randn(1, 8)) == pytest.approx(1.0, abs=1e-4)
    assert effective_rank(torch.ones(10, 4)) == 0.0
    hidden = torch.relu(torch.randn(50, 10))
    hidden[:, :3] = 0
    assert dead_share(hidden) == pytest.approx(0.3)


def test_linear_probe_reads_the_yaw_when_the_features_hold_it():
    g = torch.Generator().manual_seed(0)
    n = 600
    yaw = torch.rand(n, generator=g) * 2 * math.pi - math.pi
    labels = torch.randint(0, 3, (n,), generator=g)
    images = torch.arange(n) // 3
    informative = torch.stack([yaw.cos(), yaw.sin()], 1) * 5 + 0.1 * torch.randn(n, 2, generator=g)
    noise = torch.randn(n, 2, generator=g)
    args = dict(labels=labels, yaw=yaw, images=images, num_classes=3)
    good, bad, blind = linear_probe(informative, **args), linear_probe(noise, **args), linear_probe(None, **args)
    assert good["bin_accuracy"] > 0.6 and good["yaw_error_deg"] < 20
    assert bad["bin_accuracy"] < 0.25 and blind["bin_accuracy"] < 0.25 and bad["yaw_error_deg"] > 60


@pytest.mark.slow
def test_measure_tells_a_collapsed_3d_head_from_a_working_one():
    records = list(generate(6, 0, SynthConfig(size=(160, 120)), 1))
    dataset = SceneDataset(records, flip_prob=0.0)
    torch.manual_seed(0)
    model = build_model(ModelConfig.tiny(camera_head=True))
    healthy = measure(model, dataset, range(len(records)))
    with torch.no_grad():  # a collapsed head: its hidden layer is the same for every RoI and the gate is shut
        model.roi_heads.box3d_head.fc7.weight.zero_()
        model.roi_heads.box3d_head.fc7.bias.fill_(0.5)
        model.roi_heads.fusion.gate.weight.zero_()
        model.roi_heads.fusion.gate.bias.fill_(-40.0)
    collapsed = measure(model, dataset, range(len(records)), probe=False)
    assert healthy["rois"] == collapsed["rois"] > 10
    assert healthy["box3d"]["effective_rank"] > 3 and collapsed["box3d"]["effective_rank"] == 0.0
    assert collapsed["box3d"]["within_class"]["yaw_kl_to_class_mean"] < 1e-6
    assert healthy["box3d"]["within_class"]["yaw_kl_to_class_mean"] > 1e-4
    assert collapsed["box2d"] == healthy["box2d"]  # the other heads are untouched
    table = markdown_table({"healthy": healthy, "collapsed": collapsed})
    assert all(f"| healthy | {head} |" in table for head in HEADS) and "yaw probe on" in table

"""tools/head_retrain.py: only the 3D head trains, from a fresh start, on the model's fixed features."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from perspectivenet_core.checkpoint import load_checkpoint
from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "perspectivenet_core" / "models" / "default.safetensors"
sys.path.insert(0, str(REPO / "tools"))
import head_retrain  # noqa: E402


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["rms", "blind"])
def test_only_the_3d_head_changes(tmp_path, monkeypatch, variant):
    monkeypatch.setenv("PN_CACHE", str(tmp_path / "cache"))  # the feature cache of these scenes
    data = write_dataset(tmp_path / "data", list(generate(3, 7, SynthConfig(size=(320, 240)), 1)))
    out = tmp_path / variant
    assert head_retrain.main(["--model", str(SHIPPED), "--data", str(data), "--out", str(out), "--variant", variant,
                              "--steps", "3", "--threads", "1"]) == 0
    before, _ = load_checkpoint(SHIPPED)
    after, _ = load_checkpoint(out / "model.safetensors")
    changed = {k for k in before if k != "class_mean_sizes" and not torch.equal(before[k].float(), after[k].float())}
    assert changed and all(k.startswith(tuple(p.removesuffix(".") for p in head_retrain.HEAD_PREFIXES))
                           for k in changed), sorted(changed)[:5]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variant"] == variant and set(summary["last_quarter_mean"]) == set(head_retrain.LOSS_KEYS)


def test_rms_normalised_removes_scale_only():
    x = torch.randn(5, 8, 2, 2)
    y = head_retrain.rms_normalised(x * 37.0)
    torch.testing.assert_close(y, head_retrain.rms_normalised(x))
    torch.testing.assert_close(y.flatten(1).pow(2).mean(1), torch.ones(5), atol=1e-4, rtol=0)

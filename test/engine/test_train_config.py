"""TrainConfig: presets, learning-rate schedule, override files."""
import json

import pytest

from perspectivenet_core.engine.config import TrainConfig, load_train_config
from perspectivenet_core.model.config import ModelConfig


def test_paper_preset_is_the_papers_schedule():
    cfg = TrainConfig.paper()
    assert cfg.model == ModelConfig.paper() and cfg.short_side == 800 and cfg.batch_size == 32
    assert (cfg.lr, cfg.momentum, cfg.weight_decay) == (0.01, 0.9, 1e-4)
    assert cfg.lr_steps == (30_000, 35_000) and cfg.max_iters == 40_000 and cfg.warmup_iters > 0
    assert cfg.consistency_iter == 35_000  # L_p and L_proj join after the second decay
    assert cfg.lr_at(cfg.warmup_iters) == pytest.approx(0.01)
    assert cfg.lr_at(0) == pytest.approx(0.01 * cfg.warmup_factor)
    assert cfg.lr_at(29_999) == pytest.approx(0.01) and cfg.lr_at(30_000) == pytest.approx(1e-3)
    assert cfg.lr_at(35_000) == pytest.approx(1e-4) and cfg.lr_at(39_999) == pytest.approx(1e-4)


def test_compact_preset_decays_at_75_and_90_percent():
    cfg = TrainConfig.compact()
    assert cfg.model == ModelConfig.compact() and 2 <= cfg.batch_size <= 4
    assert [s / cfg.max_iters for s in cfg.lr_steps] == [0.75, 0.9]


def test_warmup_is_linear_and_monotone():
    cfg = TrainConfig.tiny().with_iters(400)
    cfg = TrainConfig.from_dict({"warmup_iters": 100, "warmup_factor": 0.1}, base=cfg)
    lrs = [cfg.lr_at(i) for i in range(101)]
    assert lrs == sorted(lrs) and lrs[50] == pytest.approx(cfg.lr * (0.1 * 0.5 + 0.5))


def test_with_iters_scales_the_schedule():
    cfg = TrainConfig.paper().with_iters(400)
    assert cfg.max_iters == 400 and cfg.lr_steps == (300, 350) and cfg.consistency_iter == 350
    assert cfg.warmup_iters <= 100


def test_round_trip_and_file_overrides(tmp_path):
    cfg = TrainConfig.compact()
    assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    yml = tmp_path / "run.yaml"
    yml.write_text("preset: tiny\nmax_iters: 7\nlr_steps: [4, 6]\nmodel:\n  fc_dim: 48\n  loss:\n    proj: 0.5\n")
    got = load_train_config(yml)
    assert got.max_iters == 7 and got.lr_steps == (4, 6) and got.model.fc_dim == 48
    assert got.model.min_size == ModelConfig.tiny().min_size and got.model.loss.proj == 0.5
    assert got.model.loss.pp == 1.0
    js = tmp_path / "run.json"
    js.write_text(json.dumps({"preset": "paper", "batch_size": 16}))
    assert load_train_config(js).batch_size == 16 and load_train_config(js).max_iters == 40_000
    assert load_train_config("tiny") == TrainConfig.tiny()


def test_errors_name_the_problem(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("preset: tiny\nlearning_rate: 0.1\n")
    with pytest.raises(ValueError, match=r"bad.yaml.*learning_rate"):
        load_train_config(bad)
    bad.write_text("model:\n  fc_dimm: 3\n")
    with pytest.raises(ValueError, match="fc_dimm"):
        load_train_config(bad)
    with pytest.raises(FileNotFoundError, match="nope"):
        load_train_config("nope")
    with pytest.raises(ValueError, match="lr_steps must be increasing"):
        TrainConfig(lr_steps=(5, 3))
    with pytest.raises(ValueError, match="unknown preset"):
        TrainConfig.preset("huge")

"""perspectivenet-train end to end: a few iterations on real SynthRooms files, stop, rerun resumes."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from perspectivenet_core.checkpoint import read_metadata
from perspectivenet_core.engine.cli import main
from perspectivenet_core.predictor import Predictor

CONFIG = "preset: tiny\nmax_iters: 4\nlr_steps: [2, 3]\ncheckpoint_every: 2\neval_every: 2\nflip_prob: 0.5\n"


def _trainer_log(caplog) -> str:
    """The trainer's log records (the CLI shows them on stderr: test_cli_logging.py)."""
    return "\n".join(r.getMessage() for r in caplog.records if r.name == "perspectivenet_core.engine.trainer")


def _log(run):
    return [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_cli_end_to_end_and_resume(synth_json, tmp_path, capsys):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(CONFIG)
    run = tmp_path / "run"
    args = ["--data", str(synth_json), "--val", str(synth_json), "--out", str(run), "--device", "cpu"]
    proc = subprocess.run([sys.executable, "-m", "perspectivenet_core.engine.cli", "--config", str(cfg), *args,
                           "--until", "2", "--threads", "1"],
                          env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "stopped after 2 of 4" in proc.stderr and "it/s" in proc.stderr  # tqdm's bar with the rate
    assert (run / "last.safetensors").exists() and (run / "train_state.safetensors").exists()
    assert not (run / "model.safetensors").exists()
    assert read_metadata(run / "last.safetensors").provenance["iterations"] == 2
    assert [r["iter"] for r in _log(run) if "split" not in r] == [1, 2]

    # Rerun without --config: the folder's config.json is the run's config; it continues at step 3.
    assert main(args + ["--no-progress"]) == 0
    assert "resumed at iteration 2, finished 4" in capsys.readouterr().err
    log = _log(run)
    train = [r for r in log if "split" not in r]
    val = [r for r in log if r.get("split") == "val"]
    assert [r["iter"] for r in train] == [1, 2, 3, 4] and [r["iter"] for r in val] == [2, 4]
    assert all(np.isfinite(r["loss"]) and r["loss"] > 0 and "loss_cls" in r for r in train)
    assert all(np.isfinite(r["val_loss"]) and "val_loss_pp" in r for r in val)
    # CPU time of the steps is logged and carried over the resume (the curves per CPU-minute read it).
    cpu = [r["cpu_s"] for r in train]
    assert cpu[0] > 0 and all(b > a for a, b in zip(cpu, cpu[1:])), cpu
    assert [r["cpu_s"] for r in val] == [cpu[1], cpu[3]]
    assert (run / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
    import cpu_curves  # tools/cpu_curves.py, a checkout tool

    assert cpu_curves.main(["--run", f"tiny={run}=tiny run", "--out", str(tmp_path / "curves"), "--no-real"]) == 0
    points = json.loads((tmp_path / "curves" / "cpu_curves.json").read_text())[0]["points"]
    assert [p["iter"] for p in points] == [2, 4] and points[1]["cpu_min"] == pytest.approx(cpu[3] / 60, abs=1e-3)
    assert (tmp_path / "curves" / "cpu_curves.png").read_bytes()[:4] == b"\x89PNG"
    assert "| tiny run | 4 |" in (tmp_path / "curves" / "cpu_curves.md").read_text()

    meta = read_metadata(run / "model.safetensors")
    assert meta.provenance["iterations"] == 4 and meta.provenance["data"] == str(synth_json.resolve())
    assert meta.provenance["wall_time_s"] > 0 and meta.provenance["device"] == "cpu"
    predictor = Predictor.from_checkpoint(run / "model.safetensors", score_threshold=0.0)
    image = np.zeros((128, 171, 3), np.uint8)
    K = np.array([[150.0, 0, 85], [0, 150.0, 63.5], [0, 0, 1]])
    dets = predictor.predict(image, K, 0.0, 0.0)  # the trained file loads and runs
    assert dets.boxes3d.shape == (len(dets), 7) and predictor.class_names == meta.class_names

    # Errors are one line naming the problem, exit status 2.
    assert main(["--data", str(synth_json), "--out", str(tmp_path / "empty"), "--config", "tiny", "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    assert main(args + ["--config", "tiny", "--no-progress"]) == 2
    assert "different config" in capsys.readouterr().err
    assert main(["--data", str(tmp_path / "missing.json"), "--out", str(tmp_path / "r2"), "--config", "tiny"]) == 2
    assert "missing.json" in capsys.readouterr().err


def test_init_from_starts_a_new_run_from_the_checkpoints_weights(synth_json, tmp_path, capsys):
    from perspectivenet_core.checkpoint import load_checkpoint
    from perspectivenet_core.engine.config import TrainConfig

    common = ["--data", str(synth_json), "--device", "cpu", "--no-progress"]
    assert main(common + ["--config", "tiny", "--iters", "2", "--out", str(tmp_path / "a")]) == 0
    source = tmp_path / "a" / "model.safetensors"
    weights, _ = load_checkpoint(source)

    # One step at a vanishing learning rate: the run's final weights are its starting point.
    still = tmp_path / "still.yaml"
    still.write_text("preset: tiny\nmax_iters: 1\nlr_steps: []\nwarmup_iters: 0\nlr: 1.0e-12\n")
    run = tmp_path / "b"
    assert main(common + ["--config", str(still), "--out", str(run), "--init-from", str(source)]) == 0
    assert "started at iteration 0, finished 1" in capsys.readouterr().err
    tuned, _ = load_checkpoint(run / "model.safetensors")
    assert set(tuned) == set(weights)
    differ = [k for k in weights if not torch.allclose(tuned[k], weights[k], atol=1e-8, rtol=0)]
    assert differ == [], differ[:5]
    cfg = TrainConfig.from_dict(json.loads((run / "config.json").read_text()))
    assert cfg.init_from == str(source.resolve())  # part of the run's config: a resume checks it

    # The same config from random weights ends elsewhere: the equality above is the init, not chance.
    assert main(common + ["--config", str(still), "--out", str(tmp_path / "c")]) == 0
    fresh, _ = load_checkpoint(tmp_path / "c" / "model.safetensors")
    key = "roi_heads.box_predictor.cls_score.weight"
    assert not torch.allclose(fresh[key], weights[key], atol=1e-4)


def test_init_from_bad_checkpoints_are_one_line_errors_naming_the_file(synth_json, tmp_path, capsys):
    base = ["--data", str(synth_json), "--device", "cpu", "--no-progress", "--iters", "1"]
    assert main(base + ["--config", "tiny", "--out", str(tmp_path / "x"), "--init-from",
                        str(tmp_path / "none.safetensors")]) == 2
    assert "none.safetensors does not exist" in capsys.readouterr().err
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"not a checkpoint")
    assert main(base + ["--config", "tiny", "--out", str(tmp_path / "y"), "--init-from", str(junk)]) == 2
    assert "junk.safetensors" in capsys.readouterr().err
    # Another architecture: the tensors that do not fit are named.
    assert main(base + ["--config", "tiny", "--out", str(tmp_path / "a")]) == 0
    wide = tmp_path / "wide.yaml"
    wide.write_text("preset: tiny\nmax_iters: 1\nlr_steps: []\nmodel:\n  fc_dim: 32\n")
    assert main(base + ["--config", str(wide), "--out", str(tmp_path / "z"), "--init-from",
                        str(tmp_path / "a" / "model.safetensors")]) == 2
    err = capsys.readouterr().err
    assert "model.safetensors" in err and "shape mismatch" in err


def test_init_from_may_add_a_camera_head_and_nothing_else(synth_json, tmp_path, capsys, caplog):
    """A detector trained without the camera head can learn the camera in a fine-tune (the shipped
    model's last stage); every other tensor must still fit, and the head cannot be dropped.
    """
    from perspectivenet_core.checkpoint import load_checkpoint

    common = ["--data", str(synth_json), "--device", "cpu", "--no-progress"]
    assert main(common + ["--config", "tiny", "--iters", "1", "--out", str(tmp_path / "a")]) == 0
    source = tmp_path / "a" / "model.safetensors"
    weights, meta = load_checkpoint(source)
    assert not meta.config["camera_head"] and not any(k.startswith("camera_head.") for k in weights)

    cam = tmp_path / "cam.yaml"
    cam.write_text("preset: tiny\nmax_iters: 1\nlr_steps: []\nwarmup_iters: 0\nlr: 1.0e-12\n"
                   "model:\n  camera_head: true\n")
    capsys.readouterr()
    caplog.clear()
    assert main(common + ["--config", str(cam), "--out", str(tmp_path / "b"), "--init-from", str(source)]) == 0
    assert "has no camera head; the camera head (4 tensors) starts from its initialisation" in _trainer_log(caplog)
    tuned, tuned_meta = load_checkpoint(tmp_path / "b" / "model.safetensors")
    assert tuned_meta.config["camera_head"]
    added = sorted(set(tuned) - set(weights))
    assert added and all(k.startswith("camera_head.") for k in added)
    differ = [k for k in weights if not torch.allclose(tuned[k], weights[k], atol=1e-8, rtol=0)]
    assert differ == [], differ[:5]  # the detector is the source's

    # Back from a camera-head model to one without: its camera tensors are unexpected, an error.
    assert main(common + ["--config", "tiny", "--iters", "1", "--out", str(tmp_path / "c"),
                          "--init-from", str(tmp_path / "b" / "model.safetensors")]) == 2
    err = capsys.readouterr().err
    assert "unexpected 4: camera_head." in err
    # Adding the head does not excuse another mismatch.
    wide = tmp_path / "wide.yaml"
    wide.write_text(cam.read_text() + "  fc_dim: 32\n")
    assert main(common + ["--config", str(wide), "--out", str(tmp_path / "d"), "--init-from", str(source)]) == 2
    assert "shape mismatch" in capsys.readouterr().err


def test_init_partial_starts_an_ablation_row_from_the_full_models_weights(synth_json, tmp_path, capsys, caplog):
    """S6 has no perspective branch: from the full model its branch tensors are dropped, its offset
    head starts fresh, everything shared is the full model's.
    """
    from perspectivenet_core.checkpoint import load_checkpoint
    from perspectivenet_core.engine.config import TrainConfig
    from perspectivenet_core.model.config import ablation

    common = ["--data", str(synth_json), "--device", "cpu", "--no-progress"]
    assert main(common + ["--config", "tiny", "--iters", "1", "--out", str(tmp_path / "full")]) == 0
    source = tmp_path / "full" / "model.safetensors"
    weights, _ = load_checkpoint(source)
    base = TrainConfig.tiny()
    row = dict(base.to_dict(), max_iters=1, lr_steps=[], warmup_iters=0, lr=1e-12,
               model=ablation("S6", base.model).to_dict())
    path = tmp_path / "s6.json"
    path.write_text(json.dumps(row))
    assert main(common + ["--config", str(path), "--out", str(tmp_path / "strict"), "--init-from", str(source)]) == 2
    assert "unexpected" in capsys.readouterr().err  # without init_partial: an error, as before
    path.write_text(json.dumps(dict(row, init_partial=True)))
    assert main(common + ["--config", str(path), "--out", str(tmp_path / "s6"), "--init-from", str(source)]) == 0
    assert "(partial): " in _trainer_log(caplog)
    tuned, _ = load_checkpoint(tmp_path / "s6" / "model.safetensors")
    shared = set(tuned) & set(weights)
    assert any(k.startswith("roi_heads.pp_") for k in weights) and not any(k.startswith("roi_heads.pp_") for k in tuned)
    assert set(tuned) - set(weights)  # the offset head S6 adds
    differ = [k for k in shared if not torch.allclose(tuned[k], weights[k], atol=1e-8, rtol=0)]
    assert differ == [], differ[:5]

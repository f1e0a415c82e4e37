"""``make gpu-run`` (tools/gpu_run.py) end to end at toy scale on the CPU, and its per-step budgets.

The toy run is the Makefile's own command with ``GPU_RUN_ARGS=--toy DEVICE=cpu``, run in this
process: real SynthRooms scenes, real training steps of both presets (the default one from a real
feature cache of the installed Lite0 weights), real exports, evaluations and bench_model timings.
"""
from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import gpu_run  # noqa: E402  tools/gpu_run.py, a checkout tool

#: The figures summary.json must hold for every run (values may be null where a toy model matches nothing).
EVAL_KEYS = {"mAP@0.15", "mAP_all@0.15", "AP2D@0.5", "pp_px_sym_mean", "pp_px_mean", "yaw_deg_sym_mean",
             "matched_pairs", "images"}
BENCH_KEYS = {"perspectivenet_fps", "fasterrcnn_fps", "eval_ratio", "perspectivenet_eval_s", "fasterrcnn_eval_s"}
TRAIN_KEYS = {"schedule_iters", "iterations", "finished", "stopped_at_budget", "chunks", "step_s", "startup_s",
              "last_loss", "checkpoint", "export"}


def make_command(out: Path) -> list[str]:
    """The command ``make gpu-run`` runs, at toy scale on the CPU, into ``out`` (``make -n``: nothing is built)."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    text = subprocess.run(["make", "-s", "-n", "-o", ".venv/.installed", "gpu-run", "DEVICE=cpu",
                           f"GPU_RUN_OUT={out}", "GPU_RUN_ARGS=--toy"], cwd=REPO, check=True,
                          capture_output=True, text=True).stdout
    return shlex.split(text.strip())


def test_the_budgets_fit_twelve_minutes_and_each_step_has_one():
    assert sum(gpu_run.BUDGET_S.values()) <= 12 * 60 - 30  # room for start-up and the summary
    assert set(gpu_run.BUDGET_S) == set(gpu_run.TOY_BUDGET_S)
    scale = gpu_run.gpu_scale()
    assert scale.paper_preset == "paper" and scale.budget_s == gpu_run.BUDGET_S
    eight = gpu_run.gpu_scale(8.0).budget_s  # --minutes 8: one 10-minute command with the set-up
    assert eight["train_default"] == pytest.approx(gpu_run.BUDGET_S["train_default"] * 8 / 12, abs=0.1)
    assert "--short-side" in scale.bench_args and scale.bench_args[scale.bench_args.index("--short-side") + 1] == "800"
    paper = gpu_run.paper_config(scale)
    assert paper.short_side == 800 and paper.model.min_size == 800 and paper.batch_size == 8
    assert paper.lr == pytest.approx(0.01 * 8 / 32) and paper.max_iters == scale.paper_iters
    default = gpu_run.default_config(scale, Path("/features"))
    assert default.model.frozen_trunk and default.feature_cache == "/features"


def test_training_chunks_fill_the_budget_and_stop_when_no_step_fits():
    assert gpu_run.next_until(0, 300, 20, 170.0, None, 0.0) == 20  # the first chunk measures
    assert gpu_run.next_until(20, 300, 20, 120.0, 0.5, 10.0) == 20 + int(0.9 * 110 / 0.5)  # the rest that fits
    assert gpu_run.next_until(20, 300, 20, 1000.0, 0.5, 10.0) == 300  # never past the schedule
    assert gpu_run.next_until(20, 300, 20, 10.0, 0.5, 10.0) <= 20  # no room: stop, export last.safetensors


def test_a_step_is_interrupted_at_its_budget_and_an_outer_timer_survives():
    import signal

    fired = []
    pytest_timer, _ = signal.getitimer(signal.ITIMER_REAL)  # pytest-timeout's, if it uses SIGALRM
    previous = signal.signal(signal.SIGALRM, lambda *a: fired.append(a))
    signal.setitimer(signal.ITIMER_REAL, 5.0)
    try:
        t0 = time.monotonic()
        with pytest.raises(gpu_run.StepOverBudget, match="budget of 0 s"):
            with gpu_run.budget_alarm(0.2):
                while time.monotonic() - t0 < 10:
                    time.sleep(0.01)
        assert time.monotonic() - t0 < 3
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 0 < left <= 5.0 and not fired  # the outer timer is re-armed with what it had left
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if pytest_timer:
            signal.setitimer(signal.ITIMER_REAL, pytest_timer)


@pytest.mark.slow
def test_make_gpu_run_at_toy_scale_on_the_cpu(tmp_path):
    out = tmp_path / "gpu_run_output"
    argv = make_command(out)
    assert argv[1:3] == ["tools/gpu_run.py", "--device"] and argv[-1] == "--toy", argv
    assert gpu_run.main(argv[2:]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["toy"] and summary["device"] == "cpu" and summary["device_name"]
    assert {name: s["status"] for name, s in summary["steps"].items()} == dict.fromkeys(gpu_run.BUDGET_S, "ok")
    assert all(0 < s["wall_s"] <= s["budget_s"] for s in summary["steps"].values())
    fig = summary["figures"]
    data = fig["data"]
    assert (data["train_scenes"], data["val_scenes"], data["test_scenes"]) == (4, 2, 2)
    for split, seed in (("train", 0), ("val", 1_000_000), ("test", 2_000_000)):
        images = json.loads((out / "data" / split / "synthrooms.json").read_text())["images"]
        assert min(im["id"] for im in images) == seed, split
    for name in ("train_paper", "train_default"):
        assert TRAIN_KEYS <= set(fig[name]), name
        assert fig[name]["iterations"] == fig[name]["schedule_iters"] == 2 and fig[name]["chunks"] == 2
        assert Path(fig[name]["export"]["path"]).is_file() and fig[name]["step_s"] > 0
        log = [json.loads(line) for line in (out / "runs" / name / "log.jsonl").read_text().splitlines()]
        assert [r["iter"] for r in log if "split" not in r] == [1, 2]  # real steps, the second one resumed
    assert fig["train_default"]["feature_cache"]["images"] == 4  # trained from the cache it built
    assert fig["train_default"]["backbone"] == "efficientnet_lite0"
    for name, gravities in (("eval_paper", {"gt"}), ("eval_default", {"gt", "model"})):
        assert set(fig[name]) == gravities and all(EVAL_KEYS == set(fig[name][g]) for g in gravities), name
        assert all(fig[name][g]["images"] == 2 for g in gravities)
    for name in ("paper", "default"):
        assert BENCH_KEYS <= set(fig["bench"][name]) and fig["bench"][name]["perspectivenet_fps"] > 0, name
    assert (out / "bench_model.json").is_file()
    text = (out / "summary.md").read_text()
    for needle in ("| train_default |", "bench.default.eval_ratio", "eval_default.model.mAP@0.15", "toy scale"):
        assert needle in text, needle

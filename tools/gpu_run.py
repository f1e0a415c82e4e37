"""One prepared run for a CUDA machine (``make gpu-run``): data, both presets trained, tested and benchmarked.

A checkout tool (it reads config/ and tools/recipe.py of the checkout), not part of the installed
packages. Made for one H100 with 16 CPU cores and no internet, 12 minutes in all:

    tools/gpu_run.py [--device auto|cuda|cpu] [--out gpu_run_output] [--toy]

Steps, each stopped at its budget in :data:`BUDGET_S` (a step over its budget is interrupted and
the run goes on with the next; a failed step is recorded and the run goes on too):

1. ``data``: SynthRooms with ``--workers`` = all cores: the val split (seeds 1000000+), which also
   measures the time per scene, the test split (seeds 2000000+, the README's test scenes), then
   as many training scenes (seeds 0+) as the rest of the budget holds (:attr:`Scale.train_scenes`).
2. ``train_paper`` / ``train_default``: the paper preset at one-GPU scale (:func:`paper_config`)
   and the default preset (``config/train_frozen.yaml``: frozen EfficientNet-Lite0 trained from
   the feature cache, built in ``OUT/features/`` as part of the step). Each runs in chunks with
   ``--until``: a first short chunk measures the start-up and the step time, the next ones are
   sized to end inside the budget. A schedule that did not finish is exported from its last
   checkpoint (``last.safetensors``); either way the export is the shipped format
   (``tools/recipe.py``'s ``export_shipped``, float16 weights) into ``OUT/models/``.
3. ``eval_paper`` / ``eval_default``: ``perspectivenet-eval`` of each export on the test split
   (ground-truth gravity; the default model also with its learned camera).
4. ``bench``: ``bench/bench_model.py``: the paper preset at an 800 px short side and the trained
   default network, each against Faster R-CNN with the same trunk (frames per second, ratio).
5. ``OUT/summary.json`` and ``OUT/summary.md``: every figure, each step's wall time and budget,
   the device's name.

Everything runs in this one process (the CLIs' ``main`` functions), so the interpreter and CUDA
start once. ``--toy`` is the same path at test scale on any CPU: a handful of 128×96 scenes, the
``tiny`` preset in the paper's place, two iterations each, one thread.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import io
import json
import logging
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
sys.path.insert(0, str(REPO / "bench"))
from gpu_run_summary import device_name, report_figures, summary_markdown  # noqa: E402
from recipe import MAX_MODEL_MB, export_shipped  # noqa: E402  tools/recipe.py

log = logging.getLogger("gpu_run")

DEFAULT_OUT = REPO / "gpu_run_output"
FROZEN_CONFIG = REPO / "config" / "train_frozen.yaml"

#: Wall seconds per step on the GPU machine: 625 of the 720 s, the rest for start-up (imports, CUDA) and the summary.
BUDGET_S = {
    "data": 100,           # val (measures s/scene) + test + the training scenes that fit (at most 5,000)
    "train_paper": 180,    # ResNet-50-FPN at 800 px from random weights, batch 8, 300 iterations at most
    "train_default": 180,  # the feature cache's build (~10 ms an image expected) + frozen Lite0 from it
    "export": 5,           # both exports
    "eval_paper": 40,      # 200 test scenes, ground-truth gravity
    "eval_default": 60,    # the same, and again with the learned camera
    "bench": 60,           # paper at 800 px and the default network, each against Faster R-CNN
}
#: The run :data:`BUDGET_S` is written for (``--minutes`` scales it).
TOTAL_MINUTES = 12.0
#: ``--toy`` budgets (a safety net on a loaded CPU; the toy sizes are fixed, not fitted).
TOY_BUDGET_S = dict.fromkeys(BUDGET_S, 60)
#: Seconds a training step keeps after its last chunk (reading the checkpoint and the log).
TRAIN_RESERVE_S = 3.0
#: The splits' first seeds (tools/recipe.py's SPLITS: the test split is the README's).
TRAIN_SEED, VAL_SEED, TEST_SEED = 0, 1_000_000, 2_000_000


@dataclass(frozen=True)
class Scale:
    """Sizes of one run: the GPU machine's, or the toy's for tests."""

    size: tuple[int, int]  # SynthRooms image size (W, H)
    val_scenes: int
    test_scenes: int
    train_scenes: tuple[int, int]  # (fewest, most) training scenes; the data budget picks between them
    paper_preset: str  # the preset trained in the paper's place
    paper_iters: int  # its schedule (the budget may stop it sooner)
    default_iters: int | None  # the default preset's schedule (None: config/train_frozen.yaml's own)
    first_chunk: int  # iterations of the first chunk, which measures the step time
    budget_s: dict[str, float]
    workers: int  # SynthRooms processes
    loader_workers: int  # DataLoader workers of each training run
    threads: int | None  # torch CPU threads (None: torch's choice)
    bench_args: tuple[str, ...]  # bench_model.py's options besides --presets/--checkpoint/--device
    default_overrides: dict[str, Any] = field(default_factory=dict)  # of config/train_frozen.yaml
    plots: bool = True


def gpu_scale(minutes: float = 12.0) -> Scale:
    """The GPU machine's sizes; ``minutes`` scales every budget of :data:`BUDGET_S` (written for 12)."""
    cores = os.cpu_count() or 1
    budgets = {name: round(seconds * minutes / TOTAL_MINUTES, 1) for name, seconds in BUDGET_S.items()}
    return Scale(size=(640, 480), val_scenes=100, test_scenes=200, train_scenes=(500, 5000),
                 paper_preset="paper", paper_iters=300, default_iters=None, first_chunk=20, budget_s=budgets,
                 workers=cores, loader_workers=max(1, cores - 2), threads=None,
                 bench_args=("--short-side", "800", "--n", "20", "--train-n", "3", "--threads", str(cores)))


def toy_scale() -> Scale:
    return Scale(size=(128, 96), val_scenes=2, test_scenes=2, train_scenes=(4, 4), paper_preset="tiny",
                 paper_iters=2, default_iters=2, first_chunk=1, budget_s=TOY_BUDGET_S, workers=1,
                 loader_workers=1, threads=1,
                 bench_args=("--short-side", "96", "--n", "1", "--train-n", "0", "--threads", "1"),
                 default_overrides={"short_side": 96, "batch_size": 2, "model": {"min_size": 96, "max_size": 128}},
                 plots=False)


class StepOverBudget(BaseException):
    """Raised in the main thread when a step's budget is spent (a BaseException: no CLI turns it into an error)."""


@contextlib.contextmanager
def budget_alarm(seconds: float) -> Iterator[None]:
    """Interrupt the block with :class:`StepOverBudget` after ``seconds`` (SIGALRM; an outer timer is kept)."""
    start = time.monotonic()
    outer_delay, _ = signal.getitimer(signal.ITIMER_REAL)
    outer_at = start + outer_delay if outer_delay else None

    def on_alarm(signum: int, frame: Any) -> None:
        if outer_at is not None and time.monotonic() >= outer_at and callable(outer):
            outer(signum, frame)
        raise StepOverBudget(f"over its budget of {seconds:.0f} s")

    outer = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, max(1e-3, min(seconds, outer_delay or seconds)))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, outer)
        if outer_at is not None:
            signal.setitimer(signal.ITIMER_REAL, max(1e-3, outer_at - time.monotonic()))


def _call(main: Callable[[list[str]], int | None], argv: list[str], what: str) -> None:
    """Run a CLI's ``main(argv)``; a non-zero status is an error naming the command."""
    log.info("%s: %s", what, " ".join(argv))
    status = main(argv)
    if isinstance(status, int) and status != 0:
        raise RuntimeError(f"{what} failed with status {status}: {' '.join(argv)}")


class GpuRun:
    """The steps on one output folder; :meth:`run` does them all and writes the summary."""

    def __init__(self, out: Path, device: str, scale: Scale) -> None:
        self.out, self.device, self.scale = Path(out), device, scale
        self.steps: dict[str, dict[str, Any]] = {}
        self.figures: dict[str, Any] = {}
        self.models: dict[str, Path] = {}

    def split_json(self, name: str) -> Path:
        return self.out / "data" / name / "synthrooms.json"

    # ------------------------------------------------------------------ steps
    def data(self, deadline: float) -> None:
        from perspectivenet_core.data.synth.cli import main as synth_main

        def generate(name: str, seed: int, num: int) -> float:
            folder = self.split_json(name).parent
            t0 = time.monotonic()
            _call(synth_main, ["--out", str(folder), "--num", str(num), "--seed", str(seed),
                               "--size", "{}x{}".format(*self.scale.size), "--workers", str(self.scale.workers)],
                  f"data {name}")
            return time.monotonic() - t0

        per_scene = generate("val", VAL_SEED, self.scale.val_scenes) / self.scale.val_scenes
        generate("test", TEST_SEED, self.scale.test_scenes)
        low, high = self.scale.train_scenes
        fit = int(0.85 * (deadline - time.monotonic()) / per_scene)
        num = max(low, min(high, fit))
        train_s = generate("train", TRAIN_SEED, num)
        self.figures["data"] = {"size": list(self.scale.size), "workers": self.scale.workers,
                                "val_scenes": self.scale.val_scenes, "test_scenes": self.scale.test_scenes,
                                "train_scenes": num, "s_per_scene_measured": per_scene,
                                "train_scenes_per_s": num / train_s}

    def train(self, name: str, cfg: Any, deadline: float) -> None:
        """Train ``cfg`` in ``OUT/runs/NAME`` in chunks until it finishes or the budget ends; export the model.

        The chunks end :data:`TRAIN_RESERVE_S` before ``deadline``, which leaves the step time to
        read its last checkpoint before the step's own alarm.
        """
        from perspectivenet_core.checkpoint import read_metadata
        from perspectivenet_core.engine.cli import main as train_main

        run_dir = self.out / "runs" / name
        config_file = self.out / "configs" / f"{name}.json"
        config_file.parent.mkdir(parents=True, exist_ok=True)
        config_file.write_text(json.dumps(cfg.to_dict(), indent=1) + "\n")
        argv = ["--config", str(config_file), "--data", str(self.split_json("train")), "--out", str(run_dir),
                "--device", self.device, "--no-progress"]
        argv += ["--threads", str(self.scale.threads)] if self.scale.threads else []
        done, step_s, overhead_s, chunks, stopped = 0, None, 0.0, 0, False
        try:
            while done < cfg.max_iters:
                left = deadline - TRAIN_RESERVE_S - time.monotonic()
                until = next_until(done, cfg.max_iters, self.scale.first_chunk, left, step_s, overhead_s)
                if until <= done:
                    stopped = True
                    break
                t0 = time.monotonic()
                with budget_alarm(left):
                    _call(train_main, argv + ["--until", str(until)], f"train {name}")
                chunks += 1
                times = [r["time_s"] for r in _log(run_dir) if done < r["iter"] <= until]
                steady = times[2:] or times  # the first steps warm up (allocator, cudnn)
                step_s = sum(steady) / len(steady)
                overhead_s = max(0.0, time.monotonic() - t0 - sum(times))
                done = until
        except StepOverBudget:
            stopped = True
        final = run_dir / "model.safetensors"
        source = final if final.is_file() else run_dir / "last.safetensors"
        if not source.is_file():
            cache = _read_json(Path(cfg.feature_cache) / "cache.json") if cfg.feature_cache else None
            progress = f"; feature cache {cache['done']} of {cache['count']} images built" if cache else ""
            raise RuntimeError(f"train {name}: no checkpoint in {run_dir} (the budget ended before the first "
                               f"one{progress})")
        iters = int(read_metadata(source).provenance.get("iterations", 0))
        train_log = _log(run_dir)
        self.figures[name] = {"backbone": cfg.model.backbone, "schedule_iters": cfg.max_iters, "iterations": iters,
                              "finished": final.is_file(), "stopped_at_budget": stopped, "chunks": chunks,
                              "batch_size": cfg.batch_size, "short_side": cfg.short_side,
                              "step_s": step_s, "startup_s": overhead_s,
                              "last_loss": train_log[-1]["loss"] if train_log else None,
                              "checkpoint": str(source)}
        if (run_dir / "feature_cache.json").is_file():
            self.figures[name]["feature_cache"] = _read_json(run_dir / "feature_cache.json")
        self.models[name] = source

    def export(self, deadline: float) -> None:
        for name, src in list(self.models.items()):
            dst = self.out / "models" / f"{name.removeprefix('train_')}.safetensors"
            dst.parent.mkdir(parents=True, exist_ok=True)
            # The paper's ResNet-50 network is far above the shipped-model limit; only the default one must fit.
            export_shipped(src, dst, max_mb=MAX_MODEL_MB if name == "train_default" and not self.toy else None)
            self.models[name] = dst
            self.figures[name]["export"] = {"path": str(dst), "size_mb": dst.stat().st_size / 2**20}

    @property
    def toy(self) -> bool:
        return self.scale.paper_preset != "paper"

    def evaluate(self, name: str, gravities: tuple[str, ...], deadline: float) -> None:
        from perspectivenet_core.evaluation.cli import main as eval_main

        model = self.models.get(f"train_{name}")
        if model is None:
            raise RuntimeError(f"eval {name}: no trained model (its training step failed)")
        for gravity in gravities:
            folder = self.out / "eval" / f"{name}_{gravity}"
            argv = ["--gt", str(self.split_json("test")), "--checkpoint", str(model), "--out", str(folder),
                    "--device", self.device, "--gravity", gravity, "--method", f"{name} (gpu-run, {gravity} gravity)"]
            _call(eval_main, argv + ([] if self.scale.plots else ["--no-plots"]), f"eval {name}")
            self.figures.setdefault(f"eval_{name}", {})[gravity] = report_figures(folder / "report.json")

    def bench(self, deadline: float) -> None:
        import bench_model

        model = self.models.get("train_default")
        argv = ["--presets", self.scale.paper_preset, "--device", self.device, *self.scale.bench_args,
                "--out", str(self.out / "bench_model.json")]
        argv += ["--checkpoint", str(model)] if model is not None else []
        log.info("bench: %s", " ".join(argv))
        with contextlib.redirect_stdout(io.StringIO()):  # it prints its JSON; the file and summary keep it
            report = bench_model.main(argv)
        rows = {"paper": report["presets"][self.scale.paper_preset], "default": report["presets"].get("checkpoint")}
        self.figures["bench"] = {name: None if row is None else {
            key: row[key] for key in ("perspectivenet_fps", "fasterrcnn_fps", "eval_ratio", "perspectivenet_eval_s",
                                      "fasterrcnn_eval_s", "train_ratio", "min_size", "max_size")}
            for name, row in rows.items()}

    # ------------------------------------------------------------------ the run
    def run(self) -> dict[str, Any]:
        import torch

        from perspectivenet_core.device import resolve_device

        t_start = time.monotonic()
        self.device = str(resolve_device(self.device))
        if self.scale.threads:
            torch.set_num_threads(self.scale.threads)
        self.out.mkdir(parents=True, exist_ok=True)
        paper, default = paper_config(self.scale), default_config(self.scale, self.out / "features")
        plan = [("data", self.data), ("train_paper", lambda d: self.train("train_paper", paper, d)),
                ("train_default", lambda d: self.train("train_default", default, d)), ("export", self.export),
                ("eval_paper", lambda d: self.evaluate("paper", ("gt",), d)),
                ("eval_default", lambda d: self.evaluate("default", ("gt", "model"), d)), ("bench", self.bench)]
        for name, step in plan:
            budget = self.scale.budget_s[name]
            t0 = time.monotonic()
            status = "ok"
            try:
                with budget_alarm(budget):
                    step(t0 + budget)
            except StepOverBudget as stop:
                status = f"stopped: {stop}"
            except Exception as error:  # noqa: BLE001  one step's failure is recorded; the others still run
                log.exception("step %s failed", name)
                status = f"failed: {type(error).__name__}: {error}"
            self.steps[name] = {"budget_s": budget, "wall_s": round(time.monotonic() - t0, 2), "status": status}
            log.info("step %s: %s in %.1f s (budget %s s)", name, status, self.steps[name]["wall_s"], budget)
            gc.collect()
            if self.device.startswith("cuda"):
                torch.cuda.empty_cache()
        summary = {"device": self.device, "device_name": device_name(self.device), "torch": torch.__version__,
                   "cpu_cores": os.cpu_count(), "toy": self.toy, "budget_s_total": sum(self.scale.budget_s.values()),
                   "wall_s_total": round(time.monotonic() - t_start, 2), "steps": self.steps, "figures": self.figures}
        (self.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (self.out / "summary.md").write_text(summary_markdown(summary))
        return summary


def next_until(done: int, schedule: int, first_chunk: int, left_s: float, step_s: float | None,
               overhead_s: float) -> int:
    """The ``--until`` of the next training chunk; ``<= done`` when no step fits in the ``left_s`` seconds left.

    The first chunk (``step_s`` not measured yet) is ``first_chunk`` iterations; the next ones take
    90 % of what is left after a chunk's measured start-up, at the measured seconds per step.
    """
    if step_s is None:
        return min(schedule, first_chunk)
    return min(schedule, done + int(0.9 * (left_s - overhead_s) / step_s))


def paper_config(scale: Scale) -> Any:
    """The paper preset for one GPU: batch 8 (the paper's 32 over GPUs), its learning rate scaled alike."""
    from perspectivenet_core.engine.config import TrainConfig

    cfg = TrainConfig.preset(scale.paper_preset)
    if scale.paper_preset == "paper":
        cfg = dataclasses.replace(cfg, batch_size=8, lr=cfg.lr * 8 / cfg.batch_size)
    cfg = dataclasses.replace(cfg.with_iters(scale.paper_iters), eval_every=0, num_workers=scale.loader_workers)
    return dataclasses.replace(cfg, checkpoint_every=max(1, cfg.max_iters // 10))


def default_config(scale: Scale, features: Path) -> Any:
    """config/train_frozen.yaml with its feature cache in ``features`` (and the toy's sizes with ``--toy``)."""
    from perspectivenet_core.engine.config import TrainConfig, load_train_config

    cfg = load_train_config(FROZEN_CONFIG)
    overrides = {**scale.default_overrides, "feature_cache": str(features), "num_workers": scale.loader_workers,
                 "eval_every": 0}
    cfg = TrainConfig.from_dict(overrides, base=cfg, source=str(FROZEN_CONFIG))
    if scale.default_iters is not None:
        cfg = cfg.with_iters(scale.default_iters)
    return dataclasses.replace(cfg, checkpoint_every=max(1, cfg.max_iters // 10))


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text()) if path.is_file() else None


def _log(run_dir: Path) -> list[dict[str, Any]]:
    """The training records of ``run_dir/log.jsonl`` (validation lines left out)."""
    path = run_dir / "log.jsonl"
    if not path.is_file():
        return []
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [r for r in records if "split" not in r]


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tools/gpu_run.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--device", default="auto", choices=("auto", "cuda", "cpu"), help="default: cuda if available")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT.name}/)")
    p.add_argument("--toy", action="store_true", help="test scale: a few 128x96 scenes, tiny preset, 2 iterations")
    p.add_argument("--minutes", type=float, default=TOTAL_MINUTES,
                   help=f"the whole run's wall time: every step's budget scales along (default {TOTAL_MINUTES:g}; "
                        "e.g. 8 to fit a 10-minute command with the environment's set-up)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from perspectivenet_core import configure_cli_logging

    configure_cli_logging()
    logging.getLogger("gpu_run").setLevel(logging.INFO)
    if args.out.exists() and any(args.out.iterdir()):
        print(f"gpu_run: error: --out {args.out} is not empty (each run starts from nothing)", file=sys.stderr)
        return 2
    if args.minutes <= 0:
        print(f"gpu_run: error: --minutes must be > 0; got {args.minutes}", file=sys.stderr)
        return 2
    summary = GpuRun(args.out, args.device, toy_scale() if args.toy else gpu_scale(args.minutes)).run()
    print(f"[gpu-run] {args.out / 'summary.md'}: {summary['wall_s_total']:.0f} s on {summary['device_name']}")
    return 0 if all(s["status"] == "ok" for s in summary["steps"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())

"""The recipe of the shipped default model: data, training, test evaluation, publication.

A checkout tool (it reads config/ and writes perspectivenet_core/models/ and docs/ of the
checkout), not part of the installed packages.

    tools/recipe.py [--cache DIR] [--device cpu|cuda|auto]
        [--steps data,train,eval,publish] [--dry-run]          # = make train-default

Steps (each prints the command it runs; every step may be rerun):

1. ``data``: the SynthRooms splits under ``CACHE/synthrooms/`` (:data:`SPLITS`), each only
   if missing. A split is generated into ``.NAME.tmp`` and renamed when complete, so an
   interrupted generation restarts cleanly.
2. ``train``: the :data:`STAGES` in order, each ``perspectivenet-train --config ...`` on its
   own ``CACHE/runs/NAME`` folder. Today one stage, ``default`` (``config/train_frozen.yaml``,
   issue #21): the EfficientNet-Lite0 trunk frozen at its ImageNet weights, its outputs for every
   training image and its mirror computed once into the feature cache (``$PN_CACHE/features/``,
   built by the run's first step), and the FPN, RPN, RoI branches and camera head trained from
   it. ``--previous`` runs the previous default's three stages instead (:data:`PREVIOUS_STAGES`:
   the compact network from random weights, ``compact`` and ``compact_ft``, then ``default``
   with ``config/train_default.yaml``; about 2 h 40 min on two cores). A stage starts from the
   previous one's final weights (``Stage.init_from``, passed as ``--init-from``). Each is
   resumable (rerunning continues where it stopped); a finished stage is left as it is.
3. ``eval``: model selection, then the test evaluation. Each stage's final model is evaluated
   on ``val`` (``runs/NAME/eval_val/``); the best validation mAP@0.15 (main classes) is chosen
   (``runs/selected.json``; a tie goes to the later stage), and only that model is evaluated
   on the ``test`` and ``test_730x530`` splits (``runs/NAME/eval_test*/``).
4. ``publish``: exports the selected model to ``perspectivenet_core/models/default.safetensors``
   with its weights in float16 (:func:`export_shipped`: half the size, loaded back into the
   float32 model; refused above :data:`MAX_MODEL_MB`), draws the learning curves of the stages
   up to it as one history into ``docs/results/curves.png``, and copies ``selected.json`` and its
   three evaluations' reports and plots (small files; no predictions) into ``docs/results/``.

``--config FILE`` replaces the stages by one run of FILE on ``runs/default``.
``--ship PATH`` only exports the checkpoint PATH as the shipped model (e.g. a run's
``last.safetensors``), nothing else.

``CACHE`` is ``--cache``, else ``$PN_CACHE``, else ``~/.cache/perspectivenet``. ``--tiny``
runs the same steps at toy scale (a few scenes at 128×96, the ``tiny`` preset, 2
iterations; no model size limit) for tests; use it with a temporary ``--cache`` and ``--model-out`` /
``--results-out`` outside the checkout. The sample-bag figures quoted in docs/results.md
(``docs/results/sample_bag.json``) come from ``make results`` (tools/demo.py).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import resource
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

#: The repository checkout this module lives in (config/, docs/, perspectivenet_core/models/).
REPO = Path(__file__).resolve().parents[1]
#: The shipped default model's training (issue #21): frozen Lite0 trained from the feature cache.
FROZEN_CONFIG = REPO / "config" / "train_frozen.yaml"
#: The previous default model's last stage (the compact network with the camera head, issue #11).
DEFAULT_CONFIG = REPO / "config" / "train_default.yaml"
COMPACT_CONFIG = REPO / "config" / "train_compact.yaml"
COMPACT_FT_CONFIG = REPO / "config" / "train_compact_ft.yaml"
#: The ImageNet-pretrained EfficientNet-Lite0 network (issue #11): not in the recipe until it beats it.
LITE_CONFIG = REPO / "config" / "train_lite.yaml"
FINETUNE_CONFIG = REPO / "config" / "train_default_finetune.yaml"
DEFAULT_MODEL_OUT = REPO / "perspectivenet_core" / "models" / "default.safetensors"
DEFAULT_RESULTS_OUT = REPO / "docs" / "results"
STEPS = ("data", "train", "eval", "publish")
#: Largest model file the repository ships.
MAX_MODEL_MB = 25.0
#: Files of an evaluation folder that are published (predictions.json stays in the cache).
EVAL_FILES = ("report.json", "report.md", "pr_curves.png", "pp_error_hist.png")


@dataclass(frozen=True)
class Split:
    """One SynthRooms split: folder name, first seed, number of scenes, image size."""

    name: str
    seed: int
    num: int
    size: tuple[int, int]


@dataclass(frozen=True)
class Stage:
    """One training run of the recipe: run folder name, config, and the stage whose final weights start it."""

    name: str
    config: Path | str
    init_from: str | None = None


#: The default model's training: one run of the frozen Lite0 from the feature cache
#: (FINETUNE_CONFIG is that network, for users' fine-tuning).
STAGES = (Stage("default", FROZEN_CONFIG),)
#: The previous default model's training (``--previous``): the compact detector from random weights
#: in two stages, then the stage that adds the learned camera.
PREVIOUS_STAGES = (Stage("compact", COMPACT_CONFIG), Stage("compact_ft", COMPACT_FT_CONFIG, init_from="compact"),
                   Stage("default", DEFAULT_CONFIG, init_from="compact_ft"))
TINY_STAGES = (Stage("default", "tiny"), Stage("default_ft", "tiny", init_from="default"))


#: The default model's data: train / val / test at the training camera, and a test split at
#: a camera size never used in training. Seed ranges are disjoint.
SPLITS = (
    Split("train", 0, 5000, (640, 480)),
    Split("val", 1_000_000, 200, (640, 480)),
    Split("test", 2_000_000, 200, (640, 480)),
    Split("test_730x530", 2_100_000, 100, (730, 530)),
)


@dataclass(frozen=True)
class Evaluation:
    """One test evaluation of the selected model: split, folder in the run and in docs/results/, gravity."""

    split: str
    published: str  # its folder in docs/results/; in the run folder it is eval_<published>
    gravity: str = "gt"  # "gt": the ground truth's pitch/roll (the paper's Table 1 'w/ cam'); "model": the camera head

    @property
    def folder(self) -> str:
        return f"eval_{self.published}"


#: The evaluations: both of the paper's Table 1 rows on the test split (ground-truth gravity and
#: the learned camera), and the camera size never used in training.
EVALS = (Evaluation("test", "test"), Evaluation("test", "test_learned_camera", gravity="model"),
         Evaluation("test_730x530", "test_730x530"))
#: Each stage's evaluation on the validation split (model selection), in its run folder.
VAL_EVAL = "eval_val"
#: The eval step's choice, in ``CACHE/runs/`` (and copied to docs/results/).
SELECTION_FILE = "selected.json"
#: Wall-clock and CPU time of each step, summed over reruns, in ``CACHE/runs/``.
TIMES_FILE = "recipe_times.json"
TINY_SPLITS = tuple(Split(s.name, s.seed, n, size) for s, n, size in zip(
    SPLITS, (4, 2, 2, 2), ((128, 96), (128, 96), (128, 96), (146, 106))))


def export_shipped(src: Path, dst: Path, *, max_mb: float | None = MAX_MODEL_MB) -> Path:
    """Write checkpoint ``src`` as the shipped model ``dst``: float32 parameters stored as float16.

    Buffers (e.g. the class mean sizes) stay as they are; the metadata is kept, its
    provenance gains ``shipped_export``. Loading casts the weights back into the float32
    model (``load_state_dict`` copies), so predictions change only by float16 rounding.

    Raises:
        CheckpointError: ``src`` is not a usable checkpoint. ValueError: the result exceeds ``max_mb``.
    """
    import torch

    from perspectivenet_core.checkpoint import atomic_save, load_checkpoint, load_model, read_file_metadata

    model, _ = load_model(src)  # validates the file against its config
    params = {name for name, _ in model.named_parameters()}
    state, _ = load_checkpoint(src)
    state = {k: (v.half() if k in params and v.dtype == torch.float32 else v).contiguous() for k, v in state.items()}
    metadata = read_file_metadata(src)
    provenance = json.loads(metadata.get("provenance", "{}"))
    provenance["shipped_export"] = {"from": str(src), "parameters_dtype": "float16"}
    metadata["provenance"] = json.dumps(provenance, sort_keys=True, default=str)
    size_mb = sum(v.numel() * v.element_size() for v in state.values()) / 2**20
    if max_mb is not None and size_mb > max_mb:
        raise ValueError(f"{src}: {size_mb:.1f} MB of weights even in float16 exceeds the shipped-model limit "
                         f"of {max_mb} MB")
    return atomic_save(state, metadata, dst)


def default_cache() -> Path:
    """``$PN_CACHE``, else ``~/.cache/perspectivenet`` (the core's rule: feature caches live there too)."""
    from perspectivenet_core.engine.feature_cache import default_cache_root

    return default_cache_root()


class Recipe:
    """The recipe's steps on one cache folder; ``dry_run`` prints the commands without running them."""

    def __init__(self, cache: Path, *, stages: tuple[Stage, ...] = STAGES, device: str = "auto",
                 threads: int | None = None, workers: int | None = None, iters: int | None = None,
                 splits: tuple[Split, ...] = SPLITS, model_out: Path = DEFAULT_MODEL_OUT,
                 results_out: Path = DEFAULT_RESULTS_OUT, max_model_mb: float | None = MAX_MODEL_MB,
                 dry_run: bool = False) -> None:
        if not stages:
            raise ValueError("Recipe needs at least one training stage")
        self.cache, self.stages, self.device, self.threads = Path(cache), stages, device, threads
        self.workers, self.iters, self.splits, self.dry_run = workers, iters, splits, dry_run
        self.model_out, self.results_out, self.max_model_mb = Path(model_out), Path(results_out), max_model_mb
        #: The last stage's folder: its model is evaluated and published.
        self.run_dir = self.stage_dir(stages[-1])

    def stage_dir(self, stage: Stage) -> Path:
        return self.cache / "runs" / stage.name

    def split_json(self, name: str) -> Path:
        return self.cache / "synthrooms" / name / "synthrooms.json"

    def _say(self, text: str) -> None:
        print(f"[recipe] {text}", flush=True)

    def _run(self, cmd: list[str]) -> None:
        self._say("$ " + shlex.join(cmd))
        if not self.dry_run:
            subprocess.run(cmd, check=True)

    def data(self) -> None:
        """Generate each missing split (into a temp folder, renamed when complete)."""
        for split in self.splits:
            final = self.cache / "synthrooms" / split.name
            if (final / "synthrooms.json").is_file():
                self._say(f"data: {final} exists; kept")
                continue
            if final.exists():
                raise RuntimeError(f"{final} exists without synthrooms.json; remove it to regenerate")
            tmp = final.with_name(f".{split.name}.tmp")
            self._say(f"data: generating {split.name} (seeds {split.seed}..{split.seed + split.num - 1}, "
                      f"{split.size[0]}x{split.size[1]}) into {tmp}")
            if tmp.exists() and not self.dry_run:
                shutil.rmtree(tmp)  # an interrupted earlier attempt
            cmd = [sys.executable, "-m", "perspectivenet_core.data.synth.cli", "--out", str(tmp),
                   "--num", str(split.num), "--seed", str(split.seed), "--size", "{}x{}".format(*split.size),
                   "--format", "json"] + (["--workers", str(self.workers)] if self.workers else [])
            self._run(cmd)
            self._say(f"data: rename {tmp} -> {final}")
            if not self.dry_run:
                tmp.rename(final)

    def train(self) -> None:
        """Train (or continue training) each stage in turn."""
        for stage in self.stages:
            self.train_stage(stage)

    def train_stage(self, stage: Stage) -> None:
        run_dir = self.stage_dir(stage)
        if (run_dir / "model.safetensors").is_file() and self.iters is None:
            self._say(f"train: {run_dir / 'model.safetensors'} exists; the {stage.name} stage is finished")
            return
        cmd = [sys.executable, "-m", "perspectivenet_core.engine.cli", "--config", str(stage.config),
               "--data", str(self.split_json("train")), "--out", str(run_dir), "--device", self.device,
               "--no-progress"]
        if stage.init_from is not None:
            cmd += ["--init-from", str(self.cache / "runs" / stage.init_from / "model.safetensors")]
        cmd += ["--threads", str(self.threads)] if self.threads else []
        cmd += ["--iters", str(self.iters)] if self.iters else []
        resuming = (run_dir / "train_state.safetensors").exists()
        self._say(f"train: {stage.name} stage in {run_dir} ({'resuming' if resuming else 'new run'})")
        self._run(cmd)

    def _evaluate(self, model: Path, split: str, out: Path, method: str, gravity: str = "gt") -> None:
        device = "cpu" if self.device == "auto" else self.device
        self._say(f"eval: {model} on {split} (gravity: {gravity}) -> {out}")
        self._run([sys.executable, "-m", "perspectivenet_core.evaluation.cli", "--gt", str(self.split_json(split)),
                   "--checkpoint", str(model), "--out", str(out), "--device", device, "--method", method,
                   "--gravity", gravity])

    def eval(self) -> None:
        """Model selection on ``val`` among the stages' final models, then the chosen one on both test splits.

        Writes ``runs/selected.json``: the chosen stage and every stage's validation mAP@0.15.
        """
        last = self.run_dir / "model.safetensors"
        if not last.is_file() and not self.dry_run:
            raise FileNotFoundError(f"{last}: no final model yet (run the train step to the end)")
        candidates = [st for st in self.stages if self.dry_run or (self.stage_dir(st) / "model.safetensors").is_file()]
        scores: dict[str, dict[str, float]] = {}
        for stage in candidates:
            out = self.stage_dir(stage) / VAL_EVAL
            self._evaluate(self.stage_dir(stage) / "model.safetensors", "val", out,
                           f"PerspectiveNet {stage.name} (val)")
            if not self.dry_run:
                main = json.loads((out / "report.json").read_text())["main"]
                scores[stage.name] = {"mAP": main["mAP"], "mAP_all": main["mAP_all"]}
        # The best validation mAP wins; a tie goes to the later (longer-trained) stage.
        best = max(reversed(candidates), key=lambda st: scores.get(st.name, {}).get("mAP") or 0.0)
        self._say(f"eval: selected the {best.name} stage (validation mAP@0.15 "
                  + ", ".join(f"{name} {v['mAP']:.4f}" for name, v in scores.items()) + ")")
        if not self.dry_run:
            selection = {"selected": best.name, "metric": "val mAP@0.15, main classes", "val": scores}
            self.selection_file.write_text(json.dumps(selection, indent=2) + "\n")
        model = self.stage_dir(best) / "model.safetensors"
        for ev in EVALS:
            if ev.gravity == "model" and not self.dry_run and not _has_camera_head(model):
                self._say(f"eval: {ev.published} skipped: {model} has no camera head")
                continue
            self._evaluate(model, ev.split, self.stage_dir(best) / ev.folder,
                           f"PerspectiveNet default ({ev.published})", ev.gravity)

    @property
    def selection_file(self) -> Path:
        return self.cache / "runs" / SELECTION_FILE

    def selected_stage(self) -> Stage:
        """The stage the eval step chose (the last stage in a dry run)."""
        if self.dry_run and not self.selection_file.is_file():
            return self.stages[-1]
        if not self.selection_file.is_file():
            raise FileNotFoundError(f"{self.selection_file}: no model selection yet (run the eval step)")
        name = json.loads(self.selection_file.read_text())["selected"]
        by_name = {st.name: st for st in self.stages}
        if name not in by_name:
            raise ValueError(f"{self.selection_file}: selected stage {name!r} is not one of {sorted(by_name)}")
        return by_name[name]

    def publish(self) -> None:
        """Export the selected model into the package; its reports, the selection and the curves to docs/results/."""
        stage = self.selected_stage()
        run_dir = self.stage_dir(stage)
        model = run_dir / "model.safetensors"
        copies = [(self.selection_file, self.results_out / SELECTION_FILE),
                  (self.times_file, self.results_out / TIMES_FILE)]
        copies += [(run_dir / folder / name, self.results_out / published / name)
                   for published, folder in ((("val", VAL_EVAL),) + tuple((e.published, e.folder) for e in EVALS))
                   for name in EVAL_FILES]
        self._say(f"publish: {model} -> {self.model_out} (float16 weights)")
        if not self.dry_run:
            if not model.is_file():
                raise FileNotFoundError(f"{model}: no final model to publish")
            export_shipped(model, self.model_out, max_mb=self.max_model_mb)
            self._say(f"publish: {self.model_out} is {self.model_out.stat().st_size / 2**20:.1f} MB")
        stages = self.stages[:self.stages.index(stage) + 1]
        logs = [self.stage_dir(st) / "log.jsonl" for st in stages]
        self._say(f"publish: curves of {', '.join(str(p) for p in logs)} -> {self.results_out / 'curves.png'}")
        if not self.dry_run:
            from perspectivenet_core.engine.curves import plot_curves, read_stages

            self.results_out.mkdir(parents=True, exist_ok=True)
            present = [(st, p) for st, p in zip(stages, logs) if p.is_file()]
            # Each stage's validation mAP (the model selection) at its last iteration of the joined history.
            val = json.loads(self.selection_file.read_text())["val"] if self.selection_file.is_file() else {}
            train, _, starts = read_stages([p for _, p in present])
            ends = starts + [train[-1]["iter"] if train else 0]
            points = [{"iter": end, "val_mAP@0.15": val[st.name]["mAP"], "val_mAP_all@0.15": val[st.name]["mAP_all"]}
                      for (st, _), end in zip(present, ends) if st.name in val]
            plot_curves([p for _, p in present], self.results_out / "curves.png", val_points=points)
        for src, dst in copies:
            if not self.dry_run and not src.is_file():
                self._say(f"publish: {src} missing; skipped")
                continue
            self._say(f"publish: {src} -> {dst}")
            if not self.dry_run:
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(src, dst)

    def run(self, steps: tuple[str, ...] = STEPS) -> None:
        stages = ", ".join(f"{st.name} ({st.config})" for st in self.stages)
        self._say(f"cache {self.cache}; stages {stages}; device {self.device}; steps {','.join(steps)}"
                  + (" (dry run)" if self.dry_run else ""))
        for step in steps:
            wall, cpu = time.monotonic(), _children_cpu_s()
            getattr(self, step)()
            if not self.dry_run:
                self._record_time(step, time.monotonic() - wall, _children_cpu_s() - cpu)
        self._say("done")

    @property
    def times_file(self) -> Path:
        return self.cache / "runs" / TIMES_FILE

    def _record_time(self, step: str, wall_s: float, cpu_s: float) -> None:
        """Add one step's wall-clock and CPU seconds (its commands') to ``runs/recipe_times.json``.

        A step that was rerun (after an interruption, or to continue) adds to its earlier times,
        so the file sums what building the model from nothing cost across sessions.
        """
        path = self.times_file
        times = json.loads(path.read_text()) if path.is_file() else {}
        entry = times.setdefault(step, {"wall_s": 0.0, "cpu_s": 0.0, "runs": 0})
        entry["wall_s"] += wall_s
        entry["cpu_s"] += cpu_s
        entry["runs"] += 1
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(times, indent=2) + "\n")
        self._say(f"{step}: {wall_s / 60:.1f} min wall, {cpu_s / 60:.1f} CPU-min (all runs of this step: "
                  f"{entry['wall_s'] / 60:.1f} min wall) -> {path}")


def _children_cpu_s() -> float:
    """User + system CPU seconds of the finished child processes (the steps' commands)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _has_camera_head(checkpoint: Path) -> bool:
    from perspectivenet_core.checkpoint import read_metadata

    return bool(read_metadata(checkpoint).config.get("camera_head", False))


def _steps(text: str) -> tuple[str, ...]:
    steps = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in steps if s not in STEPS]
    if bad or not steps:
        raise argparse.ArgumentTypeError(f"unknown step(s) {bad or text!r}; choose from {','.join(STEPS)}")
    return steps


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tools/recipe.py",
                                description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cache", type=Path, default=None, help="data and run folder (default $PN_CACHE or "
                                                            "~/.cache/perspectivenet)")
    p.add_argument("--device", default="auto", help="training/evaluation device: cpu | cuda | auto")
    p.add_argument("--steps", type=_steps, default=STEPS, help=f"comma-separated subset of {','.join(STEPS)}")
    stages = ", ".join(f"{st.name}: {Path(st.config).relative_to(REPO)}" for st in STAGES)
    p.add_argument("--config", default=None, help=f"one training config run instead of the stages (default: {stages})")
    p.add_argument("--previous", action="store_true",
                   help=f"the previous default model's three compact stages instead of {stages}")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads for training")
    p.add_argument("--workers", type=int, default=None, help="SynthRooms processes (default: all cores)")
    p.add_argument("--model-out", type=Path, default=DEFAULT_MODEL_OUT, help="where publish copies the model")
    p.add_argument("--results-out", type=Path, default=DEFAULT_RESULTS_OUT, help="where publish copies reports")
    p.add_argument("--ship", type=Path, default=None, metavar="CHECKPOINT",
                   help="only export CHECKPOINT as the shipped model (--model-out), float16 weights")
    p.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    p.add_argument("--tiny", action="store_true", help="toy scale for tests: tiny splits, tiny preset, 2 iterations")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.ship is not None:
        from perspectivenet_core.checkpoint import CheckpointError

        try:
            out = export_shipped(args.ship, args.model_out)
        except (CheckpointError, ValueError) as error:
            print(f"recipe: error: {error}", file=sys.stderr)
            return 2
        print(f"[recipe] shipped {args.ship} as {out} ({out.stat().st_size / 2**20:.1f} MB, float16 weights)")
        return 0
    cache = args.cache or default_cache()
    if args.tiny:
        stages = (Stage("default", args.config),) if args.config else TINY_STAGES
        recipe = Recipe(cache, stages=stages, device=args.device, threads=args.threads or 1,
                        workers=args.workers or 1, iters=2, splits=TINY_SPLITS, model_out=args.model_out,
                        results_out=args.results_out, max_model_mb=None, dry_run=args.dry_run)
    else:
        stages = (Stage("default", args.config),) if args.config else PREVIOUS_STAGES if args.previous else STAGES
        recipe = Recipe(cache, stages=stages, device=args.device, threads=args.threads,
                        workers=args.workers, model_out=args.model_out, results_out=args.results_out,
                        dry_run=args.dry_run)
    from perspectivenet_core.engine.runlock import hold_lock

    try:
        # One recipe per cache at a time (a dry run writes nothing, so it takes no lock).
        with contextlib.nullcontext() if args.dry_run else hold_lock(cache, "recipe cache"):
            recipe.run(args.steps)
    except subprocess.CalledProcessError as error:
        print(f"recipe: error: step command failed with status {error.returncode}: {shlex.join(error.cmd)}",
              file=sys.stderr)
        return error.returncode or 1
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        print(f"recipe: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

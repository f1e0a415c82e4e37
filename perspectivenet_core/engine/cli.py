r"""``perspectivenet-train``: train PerspectiveNet on an Omni3D-style JSON data set.

Single process::

    perspectivenet-train --config compact --data train.json --val val.json --out runs/compact

Data-parallel (one process per GPU, or several CPU processes with gloo)::

    torchrun --nproc_per_node 4 -m perspectivenet_core.engine.cli --config paper --data train.json \
        --out runs/paper --device cuda

Running the same command on the same ``--out`` folder continues where it stopped; the
folder's ``config.json`` is the run's config (``--config`` may then be left out).
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import sys
from pathlib import Path

import torch

from .. import configure_cli_logging
from ..categories import CLASSES
from ..checkpoint import CheckpointError
from .config import PRESETS, TrainConfig, load_train_config
from ..device import resolve_device
from .distributed import DistInfo, barrier, init_distributed, shutdown_distributed
from .runlock import FolderBusyError, hold_lock
from .trainer import STATE_FILE, Trainer

CONFIG_FILE = "config.json"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="perspectivenet-train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", help=f"a preset ({', '.join(PRESETS)}) or a YAML/JSON file of overrides "
                                    f"(default: RUN_DIR/{CONFIG_FILE} when resuming, else compact)")
    p.add_argument("--data", required=True, type=Path, help="training set, Omni3D-style JSON")
    p.add_argument("--val", type=Path, help="validation set (validation losses every eval_every steps)")
    p.add_argument("--out", required=True, type=Path, help="run folder (created; resumed if it holds a run)")
    p.add_argument("--device", default="auto", help="cpu | cuda | cuda:N | auto (default: auto)")
    p.add_argument("--iters", type=int, help="total iterations (lr steps, warm-up scale along)")
    p.add_argument("--init-from", type=Path, metavar="CHECKPOINT",
                   help="start a new run from this checkpoint's weights (fine-tuning; same architecture)")
    p.add_argument("--resume", action="store_true", help="require a run to resume in --out (error if none)")
    p.add_argument("--until", type=int, help="stop (checkpointed) after this iteration; rerun to continue")
    p.add_argument("--threads", type=int, help="torch CPU threads per process (default: torch's choice)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p.parse_args(argv)


def resolve_config(args: argparse.Namespace) -> TrainConfig:
    """The run's TrainConfig: --config (+ --iters), or the run folder's config.json."""
    saved = args.out / CONFIG_FILE
    if args.config is None and saved.exists():
        cfg = TrainConfig.from_dict(json.loads(saved.read_text()), source=str(saved))
    else:
        cfg = load_train_config(args.config or "compact")
    if args.iters is not None:
        if args.iters < 1:
            raise ValueError(f"--iters must be >= 1; got {args.iters}")
        cfg = cfg.with_iters(args.iters)
    if args.init_from is not None:
        if not args.init_from.is_file():
            raise FileNotFoundError(f"--init-from: {args.init_from} does not exist")
        cfg = dataclasses.replace(cfg, init_from=str(args.init_from.resolve()))
    return cfg


def build_trainer(cfg: TrainConfig, data: Path, out: Path, *, device: torch.device, val: Path | None = None,
                  info: DistInfo = DistInfo(), progress: bool = True) -> Trainer:
    """Data set, class mean sizes, model (seeded: the same on every process) and Trainer, as the CLI does."""
    from ..data.dataset import SceneDataset, class_mean_sizes, template_centres
    from ..data.omni3d_json import read_dataset
    from ..model.perspectivenet import build_model
    from .hooks import combine_hooks, detection_metrics_hook, validation_loss_hook

    if cfg.model.num_classes != len(CLASSES):
        raise ValueError(f"ModelConfig.num_classes={cfg.model.num_classes} but the data use the "
                         f"{len(CLASSES)} classes of perspectivenet_core.categories")
    records = read_dataset(data)
    sizes = torch.as_tensor(class_mean_sizes(records), dtype=torch.float32)
    train_set = SceneDataset(records, short_side=cfg.short_side, flip_prob=cfg.flip_prob,
                             box_jitter=cfg.box_jitter, photometric=cfg.photometric, seed=cfg.seed,
                             root=data.parent)
    torch.manual_seed(cfg.seed)  # same initial weights on every process and every rerun
    model = build_model(cfg.model, sizes)
    if cfg.model.template_init == "data" and model.roi_heads.pp_predictor is not None:
        # (a resume or --init-from replaces these weights; a new run starts from the data's modes)
        centres = template_centres(records, cfg.model.num_templates, cfg.model.template_range, seed=cfg.seed)
        model.roi_heads.pp_predictor.init_templates(torch.as_tensor(centres, dtype=torch.float32))
    model = model.to(device)
    if cfg.feature_cache is not None:  # rank 0 builds (or finishes) the cache, the others then open it
        from .feature_cache import CachedSceneDataset, ensure_feature_cache

        cache = ensure_feature_cache(cfg.feature_cache, train_set, model, cfg.model) if info.is_main else None
        barrier(info)
        if cache is None:
            cache = ensure_feature_cache(cfg.feature_cache, train_set, model, cfg.model, build=False)
        if info.is_main:  # what the cache cost, beside the run (the CPU-minute curves add its build time)
            out.mkdir(parents=True, exist_ok=True)
            (out / "feature_cache.json").write_text(json.dumps({
                "folder": str(cache.folder), "images": len(cache), "size_bytes": cache.size_bytes(),
                "build_s": cache.meta.get("build_s"), "build_cpu_s": cache.meta.get("build_cpu_s")}, indent=1) + "\n")
        train_set = CachedSceneDataset(train_set, cache)
    hook = None
    if val is not None:
        val_records = read_dataset(val)
        val_set = SceneDataset(val_records, short_side=cfg.short_side, root=val.parent)
        hook = combine_hooks(validation_loss_hook(val_set, device, seed=cfg.seed),
                             detection_metrics_hook(val_records, val.parent, device, class_names=CLASSES,
                                                    config=cfg.model))
    return Trainer(cfg, model, train_set, out_dir=out, device=device, class_names=CLASSES, info=info,
                   eval_hook=hook, data_desc=str(data.resolve()), progress=progress)


def main(argv: list[str] | None = None) -> int:
    """Entry point; a bad input (file, config, run folder) is one error line and exit status 2."""
    args = parse_args(argv)
    configure_cli_logging()
    try:
        return _run(args)
    except (ValueError, FileNotFoundError, CheckpointError, FolderBusyError) as err:
        print(f"perspectivenet-train: error: {err}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device, int(os.environ.get("LOCAL_RANK", 0)))
    info = init_distributed(device)
    try:
        # One writer per run folder: rank 0 holds the folder's lock for the whole run.
        with hold_lock(args.out) if info.is_main else contextlib.nullcontext():
            _train(args, device, info)
    finally:
        shutdown_distributed()
    return 0


def _train(args: argparse.Namespace, device: torch.device, info: DistInfo) -> None:
    cfg = resolve_config(args)
    if args.resume and not (args.out / STATE_FILE).exists():
        raise FileNotFoundError(f"--resume: {args.out / STATE_FILE} does not exist (nothing to resume)")
    trainer = build_trainer(cfg, args.data, args.out, device=device, val=args.val, info=info,
                            progress=not args.no_progress)
    if info.is_main and not (args.out / STATE_FILE).exists():  # a resumed run keeps (and checks) its own
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / CONFIG_FILE).write_text(json.dumps(cfg.to_dict(), indent=2) + "\n")
    result = trainer.train(until=args.until)
    if info.is_main:
        how = "resumed at" if result.start_iter else "started at"
        end = (f"finished {result.iterations}; model: {result.final_checkpoint}" if result.final_checkpoint
               else f"stopped after {result.iterations} of {cfg.max_iters}; rerun to continue")
        print(f"perspectivenet-train: {how} iteration {result.start_iter}, {end}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())

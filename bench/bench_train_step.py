"""Training-step time: today's recipe against a frozen trunk, from images and from the feature cache.

Three trainers on the same SynthRooms scenes (640×480, the recipe's short side 240: a 320×240 image,
padded to 320×256), the same batch (``--batch``, default 4), timed in alternation so that load from
other processes hits all alike:

- ``today``: ``TrainConfig.lite()`` — EfficientNet-Lite0 with stem and stride-2/4 stages frozen, the
  rest of the trunk training, photometric augmentation on the images;
- ``frozen``: the whole trunk frozen (``ModelConfig.frozen_trunk``), from images, no photometric;
- ``cached``: the same, from the feature cache (``TrainConfig.feature_cache``): no trunk forward.

Each figure is the median over ``--steps`` steps of ``load_s`` (fetching the batch from the trainer's
sample source: decode, flip, resize, photometric — or the memmap read) and ``step_s`` (``Trainer.step``:
forward, backward, optimizer). Also the cache's size and build time per image. The ratios against
``today`` are the figures to read; absolute seconds depend on the machine and its load.

Usage::

    python bench/bench_train_step.py [--steps 5] [--batch 4] [--threads 2] [--scenes 8] [--backbone efficientnet_lite0]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import tempfile
import time
from pathlib import Path

import torch

from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate_scene
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.config import TrainConfig

WIDTH, HEIGHT = 640, 480
#: SynthRooms seeds of this benchmark (apart from the training, validation and test ranges).
FIRST_SEED = 5_000_000


def configs(backbone: str, cache: Path) -> dict[str, TrainConfig]:
    """The three variants: today's lite recipe, its trunk frozen, and that from the cache in ``cache``."""
    today = TrainConfig.lite()
    model = dataclasses.replace(today.model, backbone=backbone)
    frozen = dataclasses.replace(today, model=dataclasses.replace(model, frozen_trunk=True), photometric=0.0)
    return {"today": dataclasses.replace(today, model=model), "frozen": frozen,
            "cached": dataclasses.replace(frozen, feature_cache=str(cache))}


def main(argv: list[str] | None = None) -> int:
    """Build the three trainers, time them in alternation, print the JSON report."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=5, help="timed steps per variant (after one warm-up step)")
    p.add_argument("--batch", type=int, default=4)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--scenes", type=int, default=8, help="training scenes (the cache holds them and their mirrors)")
    p.add_argument("--backbone", default="efficientnet_lite0",
                   choices=["efficientnet_lite0", "efficientnet_lite1", "efficientnet_lite2"])
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory(prefix="bench_train_step_") as tmp:
        root = Path(tmp)
        records = [generate_scene(FIRST_SEED + i, SynthConfig(size=(WIDTH, HEIGHT))) for i in range(args.scenes)]
        for i, rec in enumerate(records):
            rec.image_id = i
        data = write_dataset(root / "data", records)
        cfgs = configs(args.backbone, root / "cache")
        t0 = time.perf_counter()
        trainers = {name: build_trainer(dataclasses.replace(cfg, batch_size=args.batch), data, root / name,
                                        device=torch.device("cpu"), progress=False)
                    for name, cfg in cfgs.items()}
        setup_s = time.perf_counter() - t0
        cache = trainers["cached"].source.dataset.cache
        for trainer in trainers.values():
            trainer.model.train()
        times: dict[str, dict[str, list[float]]] = {n: {"load_s": [], "step_s": []} for n in trainers}
        for it in range(args.steps + 1):  # step 0 warms up each variant
            numbers = [it * args.batch + k for k in range(args.batch)]
            for name, trainer in trainers.items():
                t0 = time.perf_counter()
                batch = [trainer.source[n] for n in numbers]
                t1 = time.perf_counter()
                trainer.step(it, batch)
                t2 = time.perf_counter()
                if it:
                    times[name]["load_s"].append(t1 - t0)
                    times[name]["step_s"].append(t2 - t1)
        medians = {n: {k: round(statistics.median(v), 4) for k, v in t.items()} for n, t in times.items()}
        for m in medians.values():
            m["total_s"] = round(m["load_s"] + m["step_s"], 4)
        today = medians["today"]
        report = {
            "backbone": args.backbone, "batch": args.batch, "threads": args.threads, "steps": args.steps,
            "input": f"{WIDTH}x{HEIGHT} scenes at short side {cfgs['today'].short_side}, padded "
                     f"{cache.key.input_size[2][1]}x{cache.key.input_size[2][0]}",
            "medians": medians,
            "ratio_to_today": {n: {k: round(m[k] / today[k], 3) for k in ("step_s", "total_s")}
                               for n, m in medians.items() if n != "today"},
            "cache": {"images": len(cache), "levels": cache.meta["levels"],
                      "mb_per_image_with_mirror": round(cache.size_bytes() / len(cache) / 2**20, 3),
                      "build_s_per_image_with_mirror": round(cache.meta["build_s"] / len(cache), 4)},
            "setup_s": round(setup_s, 2),
        }
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

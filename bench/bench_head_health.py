"""Benchmark the head-health measure (perspectivenet_core.evaluation.head_health) at small N: figures and cost.

Prints JSON: per head of the shipped model (or ``--model``) the effective rank of its hidden layer, its
dead units and input scale, and the linear yaw probes, on ``--scenes`` SynthRooms test scenes rendered
here (seeds 2000000..), with the measure's wall time. The figures of record are tools/head_health.py's
on the test split (docs/model-selection.md).

    .venv/bin/python bench/bench_head_health.py [--scenes 12] [--model PATH] [--no-probe]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "perspectivenet_core" / "models" / "default.safetensors"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=12)
    parser.add_argument("--model", type=Path, default=SHIPPED)
    parser.add_argument("--no-probe", action="store_true")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    from perspectivenet_core.data.dataset import SceneDataset
    from perspectivenet_core.data.synth import SynthConfig, generate
    from perspectivenet_core.evaluation.head_health import HEADS, load_for_health, measure

    records = list(generate(args.scenes, 2_000_000, SynthConfig(size=(640, 480)), 1))
    start = time.perf_counter()
    report = measure(load_for_health(args.model), SceneDataset(records, flip_prob=0.0), range(len(records)),
                     probe=not args.no_probe and args.scenes >= 5)
    figures = {"model": str(args.model), "scenes": args.scenes, "rois": report["rois"],
               "wall_s": round(time.perf_counter() - start, 2)}
    for head in HEADS:
        if head in report:
            figures[head] = {k: report[head][k] for k in ("effective_rank", "width", "dead_share", "input_mean_abs",
                                                          "preactivation_mean_abs")}
    if "probe" in report:
        figures["probe_bin_accuracy"] = {k: v["bin_accuracy"] for k, v in report["probe"].items()}
    print(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()

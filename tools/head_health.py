"""Head health of trained checkpoints (perspectivenet_core.evaluation.head_health), as JSON and a table.

    tools/head_health.py NAME=CHECKPOINT [NAME=CHECKPOINT ...] --data SPLIT.json [--images 200]
        [--out docs/results/head_health] [--no-probe] [--threads N]

Each checkpoint is measured on the same first ``--images`` images of the split (ground-truth boxes as
RoIs); ``head_health.json`` holds every figure and ``head_health.md`` the table.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("models", nargs="+", metavar="NAME=CHECKPOINT")
    p.add_argument("--data", type=Path, required=True, help="an Omni3D JSON split (e.g. SynthRooms test)")
    p.add_argument("--images", type=int, default=200)
    p.add_argument("--out", type=Path, default=None, help="folder for head_health.json / .md (default: print only)")
    p.add_argument("--no-probe", action="store_true", help="skip the linear yaw probes")
    p.add_argument("--threads", type=int, default=None)
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    from perspectivenet_core.data.dataset import SceneDataset
    from perspectivenet_core.data.omni3d_json import read_dataset
    from perspectivenet_core.evaluation.head_health import load_for_health, markdown_table, measure

    pairs = []
    for spec in args.models:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            p.error(f"{spec!r}: give NAME=CHECKPOINT")
        pairs.append((name, Path(path)))
    records = read_dataset(args.data)
    dataset = SceneDataset(records, flip_prob=0.0, root=args.data.parent)
    indices = range(min(args.images, len(dataset)))
    reports = {}
    for name, path in pairs:
        start = time.perf_counter()
        reports[name] = {"checkpoint": str(path), **measure(load_for_health(path), dataset, indices,
                                                            probe=not args.no_probe)}
        print(f"[head_health] {name}: {reports[name]['rois']} RoIs in {time.perf_counter() - start:.0f} s",
              file=sys.stderr)
    table = markdown_table(reports)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "head_health.json").write_text(json.dumps({"data": str(args.data), "images": len(indices),
                                                               "models": reports}, indent=1) + "\n")
        (args.out / "head_health.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())

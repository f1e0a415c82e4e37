"""Benchmark SynthRooms: seconds per 640×480 scene on one core, and scenes/s on all cores.

Prints JSON: per-scene wall and CPU seconds (single process, torch and BLAS held to
one thread), the load average when measured (the figures are only comparable on an
otherwise idle machine), and the parallel throughput with ``generate(workers=W)``.

    .venv/bin/python bench/bench_synth.py [--scenes 20] [--workers N] [--size 640x480]
"""
from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=20, help="scenes per measurement")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes for the parallel run")
    parser.add_argument("--size", default="640x480", help="image size WxH")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    import numpy as np
    import torch

    torch.set_num_threads(1)
    from perspectivenet_core.data.synth import SynthConfig, generate, generate_scene

    w, h = (int(v) for v in args.size.lower().split("x"))
    config = SynthConfig(size=(w, h))
    generate_scene(args.seed + 10_000, config)  # warm-up: imports, caches
    wall, cpu, objects = [], [], 0
    for i in range(args.scenes):
        t0, c0 = time.perf_counter(), time.process_time()
        rec = generate_scene(args.seed + i, config)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        objects += len(rec.objects)
    t0 = time.perf_counter()
    n_par = sum(1 for _ in generate(args.scenes * 2, args.seed, config, workers=args.workers))
    par_s = time.perf_counter() - t0
    print(json.dumps({
        "size": [w, h], "scenes": args.scenes, "objects_per_scene": objects / args.scenes,
        "single_core_s_per_scene_wall_mean": float(np.mean(wall)),
        "single_core_s_per_scene_wall_median": float(np.median(wall)),
        "single_core_s_per_scene_cpu_mean": float(np.mean(cpu)),
        "parallel_workers": args.workers, "parallel_scenes": n_par, "parallel_scenes_per_s": n_par / par_s,
        "load_average_1min": os.getloadavg()[0], "cpu_count": os.cpu_count(),
    }, indent=1))


if __name__ == "__main__":
    main()

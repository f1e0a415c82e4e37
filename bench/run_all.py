"""Run every benchmark in bench/ with small N and gather their JSON into one file (``make bench``).

    .venv/bin/python bench/run_all.py [--out bench_results.json] [--only bench_model bench_node ...] [--smoke]

Each benchmark runs as its own process (so their thread settings and imports do not mix)
and prints one JSON object; this script stores them under their names, with the command,
its wall time and the machine's load, and prints the whole. The figures that matter are
the ratios each benchmark measures against its baseline in the same run:

- ``bench_model``: Predictor latency of the shipped model (config and weights from
  ``perspectivenet_core/models/default.safetensors``) and of the paper and compact presets
  at 640×480, against torchvision's FasterRCNN with the same backbone;
- ``bench_node``: the node's overhead per frame and replay throughput (node vs direct), with
  the shipped model;
- ``bench_synth``: SynthRooms generation speed; ``bench_eval``: evaluation speed (IoU vs shapely).
- ``bench_transport``: raw frames received between two processes per Fast DDS set-up (the table in docs/ros.md).
- ``bench_train_step``: a training step of today's recipe against a frozen trunk from images and from
  the feature cache (same batch, alternated), and the cache's size and build time per image.
- ``bench_head_health``: per head of the shipped model the effective rank of its hidden layer, dead units,
  input scale and the linear yaw probes on a few SynthRooms test scenes (tools/head_health.py at small N).
- ``bench_realism``: the share of SynthRooms objects and of real-photo boxes that ImageNet Lite0 and Lite2
  recognise (``make realism`` at small N), and its cost.

A benchmark that fails is recorded with its error and the others still run; the exit
status is then 1.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
SHIPPED = REPO / "perspectivenet_core" / "models" / "default.safetensors"

#: name → arguments (small N: the whole run takes a few minutes on a 2-core machine).
BENCHMARKS: dict[str, list[str]] = {
    "bench_model": ["--presets", "paper", "compact", "--shipped", "--n", "3", "--train-n", "1", "--threads", "1"],
    "bench_node": ["--frames", "15", "--replay-frames", "6", "--model", str(SHIPPED)],
    "bench_synth": ["--scenes", "4"],
    "bench_eval": ["--repeat", "1"],
    "bench_transport": ["--frames", "20"],
    "bench_train_step": ["--steps", "3", "--scenes", "8", "--threads", "2"],
    "bench_realism": ["--scenes", "6"],
    "bench_head_health": ["--scenes", "12"],
}


#: name → arguments of the smoke run (``--smoke``, the test suite's): every benchmark at the smallest size that
#: still runs all of its code, to catch a benchmark that no longer runs; its figures mean nothing.
SMOKE: dict[str, list[str]] = {
    "bench_model": ["--presets", "tiny", "--shipped", "--n", "1", "--train-n", "1", "--threads", "1"],
    "bench_node": ["--frames", "2", "--replay-frames", "2", "--inference-reps", "1", "--threads", "1",
                   "--model", str(SHIPPED)],
    "bench_synth": ["--scenes", "1", "--workers", "1", "--size", "160x120"],
    "bench_eval": ["--repeat", "1", "--smoke"],
    "bench_transport": ["--frames", "2", "--smoke"],
    "bench_train_step": ["--steps", "1", "--scenes", "2", "--threads", "1"],
    "bench_realism": ["--scenes", "1", "--classifiers", "efficientnet_lite0"],
    "bench_head_health": ["--scenes", "2", "--no-probe"],
}


def parse_json_output(text: str) -> dict:
    """The JSON object a benchmark printed (from its first line starting with '{')."""
    lines = text.splitlines()
    start = next((i for i, line in enumerate(lines) if line.startswith("{")), None)
    if start is None:
        raise ValueError("no JSON object in the output")
    return json.loads("\n".join(lines[start:]))


def run_one(name: str, args: list[str]) -> dict:
    cmd = [sys.executable, str(BENCH / f"{name}.py"), *args]
    print(f"[bench] $ {' '.join(cmd)}", file=sys.stderr, flush=True)
    load, start = os.getloadavg()[0], time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO)
    entry: dict = {"command": cmd[1:], "wall_s": round(time.perf_counter() - start, 1),
                   "load_average_1min_at_start": round(load, 2)}
    if proc.returncode != 0:
        entry["error"] = f"exit status {proc.returncode}: {proc.stderr.strip()[-2000:]}"
        return entry
    try:
        entry["figures"] = parse_json_output(proc.stdout)
    except ValueError as error:
        entry["error"] = f"{error}: {proc.stdout[-2000:]}"
    return entry


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=REPO / "bench_results.json")
    p.add_argument("--only", nargs="+", choices=list(BENCHMARKS), default=list(BENCHMARKS))
    p.add_argument("--smoke", action="store_true", help="each benchmark at the smallest size (does it still run?)")
    args = p.parse_args(argv)
    table = SMOKE if args.smoke else BENCHMARKS
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=REPO)
    results: dict = {"meta": {"created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                              "git_commit": commit.stdout.strip() or None, "cpu_count": os.cpu_count(),
                              "machine": platform.machine(), "python": platform.python_version()}}
    for name in args.only:
        results[name] = run_one(name, table[name])
        status = "failed" if "error" in results[name] else "ok"
        print(f"[bench] {name}: {status} in {results[name]['wall_s']} s", file=sys.stderr, flush=True)
    if args.smoke and "figures" in results.get("bench_node", {}):  # both of its cases ran: 0 and 20 detections
        node = results["bench_node"]["figures"]["node"]
        if not (node["0_detections"]["detections_per_frame"] == 0 < node["20_detections"]["detections_per_frame"]):
            results["bench_node"]["error"] = f"the 0- and 20-detection cases did not both run: {node}"
    text = json.dumps(results, indent=1)
    args.out.write_text(text + "\n")
    print(text)
    print(f"[bench] wrote {args.out}", file=sys.stderr)
    return 1 if any("error" in v for k, v in results.items() if k != "meta") else 0


if __name__ == "__main__":
    sys.exit(main())

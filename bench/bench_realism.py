"""Benchmark the realism measure (tools/realism.py, issue 25) at small N: shares recognised and its cost.

Prints JSON: per classifier the share of SynthRooms objects and of the real photos' reference
boxes recognised (top-5 ImageNet class of their kind), the objects measured, and the measure's
wall time (scene generation included). The figures of record are ``make realism``'s (60 scenes).

    .venv/bin/python bench/bench_realism.py [--scenes 6] [--classifiers efficientnet_lite0 ...]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))
import realism  # noqa: E402  tools/realism.py


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=6, help="SynthRooms test scenes (640x480)")
    parser.add_argument("--classifiers", nargs="+", default=list(realism.DEFAULT_CLASSIFIERS))
    args = parser.parse_args()
    report = realism.measure(scenes=args.scenes, classifiers=tuple(args.classifiers))
    figures: dict = {"scenes": args.scenes, "wall_s": report["wall_s"]}
    for name, entry in report["classifiers"].items():
        figures[name] = {key: {"recognised": entry[key]["recognised"], "objects": entry[key]["objects"],
                               "share": entry[key]["share"]} for key in ("synthrooms", "photos") if key in entry}
    print(json.dumps(figures, indent=1))


if __name__ == "__main__":
    main()

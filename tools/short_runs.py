"""Short training runs of equal length, side by side, on the validation split (docs/model-selection.md).

    .venv/bin/python tools/short_runs.py [--cache DIR] [--iters 500] [--parallel 2] [--table-only]

Each row of :data:`ROWS` is ``perspectivenet-train --config config/short_runs/ROW.yaml --iters N``
(the default model's own config for the last row) on ``CACHE/short/ROW``, all with the same
data (``CACHE/synthrooms/train``), seed, schedule shape and length; ``--parallel`` runs at a
time, one torch thread each. Then each final model is evaluated on ``CACHE/synthrooms/val``
(ground-truth gravity) and the table is written to ``docs/results/short_runs.md`` and
``short_runs.json``. Finished runs and evaluations are kept, so a rerun only fills what is
missing (``--table-only``: no training or evaluation at all). ``CACHE`` as the recipe's.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: (run name, config file, what the row adds), in the order of the table.
ROWS = (
    ("a_compact_scratch", "config/short_runs/a_compact_scratch.yaml",
     "previous default: MobileNetV3-FPN from random weights (GroupNorm)"),
    ("b_pretrained", "config/short_runs/b_pretrained.yaml",
     "ImageNet EfficientNet-Lite0-FPN + camera head; paper's targets and schedule"),
    ("c_symmetry", "config/short_runs/c_symmetry.yaml", "+ symmetry-aware targets"),
    ("d_full", "config/train_lite.yaml",
     "+ consistency losses from 40 %, data-initialised templates in (-0.5, 1.5), photometric randomisation"),
)


def _train(cache: Path, name: str, config: str, iters: int) -> None:
    run = cache / "short" / name
    if (run / "model.safetensors").is_file():
        return
    cmd = [sys.executable, "-m", "perspectivenet_core.engine.cli", "--config", str(REPO / config),
           "--data", str(cache / "synthrooms" / "train" / "synthrooms.json"), "--out", str(run),
           "--device", "cpu", "--no-progress", "--threads", "1", "--iters", str(iters)]
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def _evaluate(cache: Path, name: str) -> None:
    run = cache / "short" / name
    if (run / "eval_val" / "report.json").is_file():
        return
    cmd = [sys.executable, "-m", "perspectivenet_core.evaluation.cli", "--gt",
           str(cache / "synthrooms" / "val" / "synthrooms.json"), "--checkpoint", str(run / "model.safetensors"),
           "--out", str(run / "eval_val"), "--device", "cpu", "--method", f"short run {name} (val)", "--no-plots"]
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _row(cache: Path, name: str, what: str) -> dict:
    run = cache / "short" / name
    report = json.loads((run / "eval_val" / "report.json").read_text())
    from perspectivenet_core.evaluation import main_errors

    e = main_errors(report)
    log = [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines() if line.strip()]
    train = [r for r in log if "loss" in r]
    tail = train[-50:]
    entropy = [r["template_entropy"] for r in tail if "template_entropy" in r]
    return {
        "run": name, "what": what, "iters": train[-1]["iter"] if train else 0,
        "mAP": report["main"]["mAP"], "mAP_all": report["main"]["mAP_all"],
        "AP2D": report["ap2d@0.5"]["mAP"], "pp_px": e["pp_px"]["mean"], "pp_px_sym": e["pp_px_sym"]["mean"],
        "yaw_deg": e["yaw_deg"]["mean"], "yaw_deg_sym": e["yaw_deg_sym"]["mean"],
        "template_entropy": sum(entropy) / len(entropy) if entropy else None,
        "loss_last50": sum(r["loss"] for r in tail) / max(1, len(tail)),
    }


def _table(rows: list[dict]) -> str:
    def pct(x):
        return "—" if x is None else f"{100 * x:.2f}"

    def num(x, f=".1f"):
        return "—" if x is None else format(x, f)

    lines = ["| run | what it adds | mAP@0.15 (10 main) | mAP@0.15 (all) | AP2D@0.5 | PP px | PP px sym.-aware "
             "| yaw ° | yaw ° sym.-aware | mixture entropy |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['what']} | {pct(r['mAP'])} | {pct(r['mAP_all'])} | {pct(r['AP2D'])} | "
                     f"{num(r['pp_px'])} | {num(r['pp_px_sym'])} | {num(r['yaw_deg'])} | {num(r['yaw_deg_sym'])} | "
                     f"{num(r['template_entropy'], '.2f')} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cache", type=Path, default=None,
                   help="as the recipe's (default $PN_CACHE or ~/.cache/perspectivenet)")
    p.add_argument("--iters", type=int, default=500, help="iterations of every run")
    p.add_argument("--parallel", type=int, default=2, help="runs at a time (one torch thread each)")
    p.add_argument("--table-only", action="store_true", help="only write the table of what is there")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "results")
    args = p.parse_args(argv)
    sys.path.insert(0, str(REPO))
    from recipe import default_cache  # tools/recipe.py

    cache = args.cache or default_cache()
    if not args.table_only:
        with ThreadPoolExecutor(args.parallel) as pool:
            list(pool.map(lambda row: _train(cache, row[0], row[1], args.iters), ROWS))
            list(pool.map(lambda row: _evaluate(cache, row[0]), ROWS))
    rows = [_row(cache, name, what) for name, _, what in ROWS if (cache / "short" / name / "eval_val").is_dir()]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "short_runs.json").write_text(json.dumps(rows, indent=1) + "\n")
    text = (f"Short runs of {args.iters} iterations each (batch 4, 320×240, the same data, seed and schedule shape),"
            " evaluated on synthrooms/val (200 scenes, ground-truth gravity; tools/short_runs.py).\n\n" + _table(rows))
    (args.out / "short_runs.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Learning curves per CPU-minute: validation figures of training runs against the CPU time they took.

    tools/cpu_curves.py --run NAME=RUN_DIR[=LABEL] [--run ...] --out docs/results [--stem cpu_curves]
        [--real-dir data/sunrgbd_samples] [--no-real]

Each run folder is a ``perspectivenet-train`` run trained with ``--val`` and ``eval_every``: its
``log.jsonl`` holds one ``"split": "val"`` record per evaluation with ``cpu_s``, the training
process's CPU seconds (all threads) spent in training steps so far. A run trained from the
feature cache (``feature_cache.json`` in its folder) is charged the CPU time of building the
cache as well, at its start: the cache is part of that recipe's cost. Evaluations are not
charged (every recipe is evaluated the same way).

Writes ``OUT/STEM.png`` (validation mAP@0.15 of the 10 main classes with the ground-truth
gravity, AP2D@0.5 and the symmetry-aware perspective-point error against CPU minutes, one line
per run), ``OUT/STEM.json`` (every point, and each final model's real-photo count: reference boxes
of the sample photos found by a same-class detection at 2D IoU >= 0.5, score >= 0.5, the learned
camera (a fixed 15° pitch for a model without one), as ``make demo-real`` counts them) and
``OUT/STEM.md`` (the final points as a table).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parent
if str(TOOLS) not in sys.path:
    sys.path.insert(0, str(TOOLS))

from demo import REAL_DIR, TYPICAL_PITCH_DEG, has_camera_head, reference_matches  # noqa: E402  tools/demo.py

#: (log key, panel title, higher is better) of the plotted figures.
FIGURES = (("val_mAP3d_main", "val mAP@0.15 (10 main classes, GT gravity)", True),
           ("val_mAP2d", "val AP2D@0.5", True),
           ("val_pp_px_sym", "val perspective-point error (px, symmetry-aware)", False))


def parse_run(text: str) -> tuple[str, Path, str]:
    """``NAME=DIR[=LABEL]`` → (name, folder, label)."""
    parts = text.split("=", 2)
    if len(parts) < 2 or not parts[0] or not parts[1]:
        raise argparse.ArgumentTypeError(f"--run wants NAME=RUN_DIR[=LABEL]; got {text!r}")
    return parts[0], Path(parts[1]), parts[2] if len(parts) > 2 else parts[0]


def read_points(run: Path) -> dict:
    """The run's validation points (CPU minutes, figures), its cache cost and its final model, if any."""
    log = run / "log.jsonl"
    if not log.is_file():
        raise FileNotFoundError(f"{run}: no log.jsonl (not a training run folder)")
    from perspectivenet_core.engine.curves import read_log

    train, val = read_log(log)
    cache = json.loads((run / "feature_cache.json").read_text()) if (run / "feature_cache.json").is_file() else None
    offset = float(cache.get("build_cpu_s") or 0.0) if cache else 0.0
    vals = [r for r in val if "cpu_s" in r]
    if not vals:
        raise ValueError(f"{log}: no validation record with cpu_s (train with --val and eval_every)")
    steps = [r for r in train if "cpu_s" in r]
    points = [{"iter": r["iter"], "cpu_min": (r["cpu_s"] + offset) / 60.0,
               **{k: r.get(k) for k, _, _ in FIGURES}} for r in vals]
    return {"points": points, "cache_cpu_min": offset / 60.0, "cache": cache,
            "train_cpu_min": steps[-1]["cpu_s"] / 60.0 if steps else None,
            "iters": steps[-1]["iter"] if steps else None,
            "final_model": str(run / "model.safetensors") if (run / "model.safetensors").is_file() else None}


def real_count(model: str, folder: Path) -> dict:
    """``make demo-real``'s count for ``model``: reference boxes found (score >= 0.5).

    Gravity as ``make demo-real`` takes it: the learned camera, or for a model without a camera head
    a fixed pitch of ``TYPICAL_PITCH_DEG`` (the result says which, ``pitch_deg``).
    """
    from perspectivenet_core.predictor import Predictor

    predictor = Predictor.from_checkpoint(model)
    predictor.score_threshold = 0.5
    pitch_deg = None if has_camera_head(predictor) else TYPICAL_PITCH_DEG
    return {**reference_matches(folder, predictor, pitch_deg), "pitch_deg": pitch_deg}


def plot(runs: list[dict], path: Path) -> None:
    """One panel per figure, one line per run; the legend carries the real-photo counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FIGURES), figsize=(5.2 * len(FIGURES), 4.2))
    for run in runs:
        real = run.get("real")
        label = run["label"] + (f" (real photos {real['found']}/{real['reference_boxes']})" if real else "")
        for ax, (key, title, _) in zip(axes, FIGURES):
            pts = [p for p in run["points"] if p[key] is not None]
            scale = 1.0 if key.startswith("val_pp") else 100.0
            ax.plot([p["cpu_min"] for p in pts], [scale * p[key] for p in pts], marker="o", ms=3, label=label)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel("CPU minutes (training steps + feature cache build)")
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table(runs: list[dict]) -> str:
    """The final point of each run as a Markdown table."""
    lines = ["| run | iterations | CPU min (cache) | val mAP@0.15 | val AP2D@0.5 | val PP px (sym) | real photos |",
             "|---|---|---|---|---|---|---|"]
    for run in runs:
        last = run["points"][-1]
        real = run.get("real")

        def pct(x):
            return "—" if x is None else f"{100 * x:.1f}"

        pp = "—" if last["val_pp_px_sym"] is None else f"{last['val_pp_px_sym']:.1f}"
        lines.append(f"| {run['label']} | {last['iter']} | {last['cpu_min']:.0f} ({run['cache_cpu_min']:.0f}) | "
                     f"{pct(last['val_mAP3d_main'])} | {pct(last['val_mAP2d'])} | {pp} | "
                     + (f"{real['found']} / {real['reference_boxes']}" if real else "—") + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], prog="tools/cpu_curves.py")
    p.add_argument("--run", type=parse_run, action="append", required=True, help="NAME=RUN_DIR[=LABEL]")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--stem", default="cpu_curves")
    p.add_argument("--real-dir", type=Path, default=REAL_DIR)
    p.add_argument("--no-real", action="store_true", help="leave out the real-photo counts")
    args = p.parse_args(argv)
    runs = []
    for name, folder, label in args.run:
        run = {"name": name, "label": label, "folder": str(folder), **read_points(folder)}
        if run["final_model"] and not args.no_real:
            run["real"] = real_count(run["final_model"], args.real_dir)
        runs.append(run)
    args.out.mkdir(parents=True, exist_ok=True)
    plot(runs, args.out / f"{args.stem}.png")
    (args.out / f"{args.stem}.json").write_text(json.dumps(runs, indent=1) + "\n")
    (args.out / f"{args.stem}.md").write_text(table(runs))
    print(table(runs), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The paper's ablation study (Table 3 and §4.4) on one protocol (docs/ablations.md).

    .venv/bin/python tools/ablations.py [--cache DIR] [--init CHECKPOINT] [--iters 600] [--config FILE]
        [--parallel 2] [--device cpu|cuda] [--table-only]            # = make ablations

Every row of :data:`ROWS` is the default model's last stage (``config/train_default.yaml``:
network, 320×240 input, data, augmentation, schedule shape) with only its ablated part changed
(``model.config.ablation``, or ``pp_branch: heatmap``), trained for ``--iters`` iterations from
the same weights (``--init``, default the recipe's stage-2 detector
``CACHE/runs/compact_ft/model.safetensors``; ``init_partial``: what a row lacks is dropped,
what it adds — S1/S6's centre offset, the heatmap head, the camera head — starts fresh) on
``CACHE/ablations/ROW``, then evaluated on ``CACHE/synthrooms/test`` (ground-truth gravity).
The full model and the row closest to it are trained again with a second seed (data order,
augmentation, fresh heads), so that the table can tell differences from seed noise. Writes
``docs/results/ablations/`` (``ablations.md``, ``ablations.json``, ``ablations.png`` and
``heatmap_vs_template.png``: the same test frames with both perspective-point branches).
Finished runs and evaluations are kept, so a rerun fills only what is missing.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

#: (row, ablation name or "full" / "heatmap", what it removes), in the order of the paper's Table 3.
ROWS = (
    ("full", "full", "the full model"),
    ("S1", "S1", "no perspective-point branch; the projected centre is a 2D offset (CooP); L_proj kept"),
    ("S2", "S2", "fusion without the gate (sum)"),
    ("S3", "S3", "hard 0/1 gate"),
    ("S4", "S4", "no perspective loss L_p"),
    ("S5", "S5", "no consistency loss L_proj"),
    ("S6", "S6", "no perspective branch, no L_p, no L_proj"),
    ("heatmap", "heatmap", "perspective points from heatmaps instead of templates (§4.4)"),
)
#: The paper's SUN RGB-D figures: mAP@0.15 (Table 3) and the perspective-point error (§4.4, px).
PAPER_MAP = {"full": 39.09, "S1": 35.23, "S2": 38.63, "S3": 38.87, "S4": 39.01, "S5": 37.43, "S6": 32.97}
PAPER_PP_PX = {"full": 6.37, "heatmap": 10.25}
#: Seed of the first pass; the second seed of the seed-noise pair.
SEEDS = (0, 1)
FIGURE_FRAMES = 3  # test frames in heatmap_vs_template.png


def row_config(kind: str, seed: int, iters: int, init: Path,
               base_config: Path = REPO / "config" / "train_default.yaml") -> dict:
    """The full TrainConfig (as a dict) of one row: the default stage with only its part changed."""
    import dataclasses

    from perspectivenet_core.engine.config import load_train_config
    from perspectivenet_core.model.config import ablation

    base = load_train_config(base_config).with_iters(iters)
    if kind == "full":
        model = base.model
    elif kind == "heatmap":
        model = dataclasses.replace(base.model, pp_branch="heatmap")
    else:
        model = ablation(kind, base.model)
    cfg = dataclasses.replace(base, model=model, seed=seed, init_from=str(init.resolve()), init_partial=True)
    return cfg.to_dict()


def run_name(row: str, seed: int) -> str:
    return row if seed == SEEDS[0] else f"{row}_seed{seed}"


def _train(cache: Path, row: str, kind: str, seed: int, args: argparse.Namespace) -> None:
    run = cache / "ablations" / run_name(row, seed)
    if (run / "model.safetensors").is_file():
        return
    run.mkdir(parents=True, exist_ok=True)
    config = run.with_name(run.name + ".json")  # beside the run folder, so a resume finds the same file
    config.write_text(json.dumps(row_config(kind, seed, args.iters, args.init, args.config), indent=1) + "\n")
    cmd = [sys.executable, "-m", "perspectivenet_core.engine.cli", "--config", str(config),
           "--data", str(cache / "synthrooms" / "train" / "synthrooms.json"), "--out", str(run),
           "--device", args.device, "--no-progress", "--threads", "1"]
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _evaluate(cache: Path, name: str, device: str) -> None:
    run = cache / "ablations" / name
    if (run / "eval_test" / "report.json").is_file():
        return
    cmd = [sys.executable, "-m", "perspectivenet_core.evaluation.cli", "--gt",
           str(cache / "synthrooms" / "test" / "synthrooms.json"), "--checkpoint", str(run / "model.safetensors"),
           "--out", str(run / "eval_test"), "--device", device, "--method", f"ablation {name} (test)",
           "--no-plots"]
    print("$ " + " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _figures(cache: Path, name: str) -> dict:
    report = json.loads((cache / "ablations" / name / "eval_test" / "report.json").read_text())
    from perspectivenet_core.evaluation import main_errors

    e = main_errors(report)

    def pct(x: float | None) -> float | None:
        return None if x is None else 100 * x

    return {"mAP": 100 * report["main"]["mAP"], "mAP_all": pct(report["main"]["mAP_all"]),
            "AP2D": pct(report["ap2d@0.5"]["mAP"]), "pp_px": e["pp_px"]["mean"], "pp_px_sym": e["pp_px_sym"]["mean"],
            "center_m": e["center_m"]["mean"], "yaw_deg_sym": e["yaw_deg_sym"]["mean"], "n_pairs": e["n_pairs"]}


def closest_row(first: dict[str, dict]) -> str:
    """The ablation row whose mAP is closest to the full model's (the one most likely lost in seed noise)."""
    rows = [r for r in first if r != "full"]
    return min(rows, key=lambda r: abs(first["full"]["mAP"] - first[r]["mAP"]))


def _num(x: float | None, spec: str = ".2f") -> str:
    return "—" if x is None else format(x, spec)


def _table(results: dict[str, dict], seeds: dict[str, list[float]]) -> str:
    full = results["full"]
    lines = ["| row | what it removes | mAP@0.15 (10 main) | full − row | paper mAP | paper full − row "
             "| mAP (all) | AP2D@0.5 | PP px | PP px sym.-aware | centre m | yaw ° sym.-aware |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row, _, what in ROWS:
        if row not in results:
            continue
        r = results[row]
        spread = f" (seeds: {', '.join(f'{v:.2f}' for v in seeds[row])})" if len(seeds.get(row, [])) > 1 else ""
        paper = PAPER_MAP.get(row)
        paper_diff = "—" if paper is None or row == "full" else f"{PAPER_MAP['full'] - paper:+.2f}"
        diff = "—" if row == "full" else _num(full["mAP"] - r["mAP"], "+.2f")
        lines.append(f"| {row} | {what} | {r['mAP']:.2f}{spread} | {diff} | {_num(paper)} | {paper_diff} | "
                     f"{_num(r['mAP_all'])} | {_num(r['AP2D'])} | {_num(r['pp_px'], '.1f')} | "
                     f"{_num(r['pp_px_sym'], '.1f')} | {_num(r['center_m'])} | {_num(r['yaw_deg_sym'], '.1f')} |")
    return "\n".join(lines) + "\n"


def _plot(results: dict[str, dict], seeds: dict[str, list[float]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = [r for r, _, _ in ROWS if r in results and r in PAPER_MAP]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    ours = [results[r]["mAP"] for r in rows]
    ax.bar(x - 0.2, ours, 0.4, label="ours (SynthRooms test)")
    ax.bar(x + 0.2, [PAPER_MAP[r] for r in rows], 0.4, label="paper (SUN RGB-D)")
    for i, r in enumerate(rows):  # every seed of a row, as dots
        if len(seeds.get(r, [])) > 1:
            ax.plot([i - 0.2] * len(seeds[r]), seeds[r], "k.", ms=6)
    ax.set_xticks(x, rows)
    ax.set_ylabel("mAP@0.15 (10 main classes) %")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Ablations (dots: the seeds of a row)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def _heatmap_figure(cache: Path, out: Path) -> None:
    """The first test frames with the template branch (full) and the heatmap branch side by side."""
    import cv2
    import numpy as np

    from perspectivenet_core.data.omni3d_json import read_dataset
    from perspectivenet_core.predictor import Predictor
    from perspectivenet_core.visualization import draw_detections

    test = cache / "synthrooms" / "test" / "synthrooms.json"
    records = read_dataset(test)[:FIGURE_FRAMES]
    tiles = []
    for name in ("full", "heatmap"):
        predictor = Predictor.from_checkpoint(cache / "ablations" / name / "model.safetensors", score_threshold=0.5)
        column = []
        for rec in records:
            image = rec.load_image(test.parent)
            det = predictor.predict(image, rec.K, rec.pitch, rec.roll)
            drawn = draw_detections(image, det.boxes2d, det.points, det.class_names, point_ids=False)
            drawn = cv2.resize(drawn, (320, 240), interpolation=cv2.INTER_AREA)
            cv2.putText(drawn, "templates (full)" if name == "full" else "heatmaps", (6, 18),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
            column.append(drawn)
        tiles.append(np.concatenate(column, 0))
    cv2.imwrite(str(out), cv2.cvtColor(np.concatenate(tiles, 1), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])


def matched_points(records: list, preds: dict, min_iou: float = 0.5) -> dict[tuple[int, int], np.ndarray]:
    """Per non-ignored GT object ``(image_id, object index)``: the points of the detection matched to it.

    Same class, 2D IoU >= ``min_iou``, greedy by score: the evaluation's matching
    (matching.match_same_class); objects flagged ``ignore`` are not targets.
    """
    from perspectivenet_core.evaluation import iou2d
    from perspectivenet_core.evaluation.matching import match_same_class

    out = {}
    for rec in records:
        pred = preds.get(rec.image_id)
        gts = [(k, o) for k, o in enumerate(rec.objects) if not o.ignore]
        if pred is None or not len(pred) or not gts:
            continue
        iou = iou2d(np.asarray(pred.boxes2d, dtype=np.float64), np.array([o.box2d for _, o in gts]))
        matched = match_same_class(iou, pred.scores, np.array(pred.class_names), np.array([o.category for _, o in gts]),
                                   min_iou)
        for d in np.nonzero(matched >= 0)[0]:
            out[(rec.image_id, gts[matched[d]][0])] = pred.points[d]
    return out


def pp_on_shared_objects(cache: Path, rows: tuple[str, str] = ("full", "heatmap")) -> dict:
    """§4.4's comparison: the perspective-point error of two rows on the GT objects both detect."""
    from perspectivenet_core.data.omni3d_json import read_dataset
    from perspectivenet_core.evaluation.predictions import read_predictions

    test = cache / "synthrooms" / "test" / "synthrooms.json"
    records = read_dataset(test)
    gt = {(rec.image_id, k): o.points for rec in records for k, o in enumerate(rec.objects)}
    matched = [matched_points(records, read_predictions(cache / "ablations" / row / "eval_test" / "predictions.json",
                                                        records)) for row in rows]
    shared = sorted(set(matched[0]) & set(matched[1]))
    result = {"objects": len(shared)}
    for row, m in zip(rows, matched):
        errors = [np.linalg.norm(m[key] - gt[key], axis=-1).mean() for key in shared]
        result[row] = float(np.nanmean(errors)) if errors else None
    return result


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cache", type=Path, default=None,
                   help="as the recipe's (default $PN_CACHE or ~/.cache/perspectivenet)")
    p.add_argument("--init", type=Path, default=None,
                   help="the weights every row starts from (default CACHE/runs/compact_ft/model.safetensors)")
    p.add_argument("--iters", type=int, default=600, help="iterations of every row")
    p.add_argument("--config", type=Path, default=REPO / "config" / "train_default.yaml",
                   help="the protocol every row changes one part of (default: the default model's last stage)")
    p.add_argument("--parallel", type=int, default=2, help="runs at a time (one torch thread each)")
    p.add_argument("--device", default="cpu", help="cpu | cuda")
    p.add_argument("--rows", default=",".join(r for r, _, _ in ROWS),
                   help="comma-separated subset of the rows (default: all; 'full' is always run)")
    p.add_argument("--table-only", action="store_true", help="only write the table of what is there")
    p.add_argument("--out", type=Path, default=REPO / "docs" / "results" / "ablations")
    args = p.parse_args(argv)
    known = [r for r, _, _ in ROWS]
    wanted = {"full", *args.rows.split(",")} - {""}
    if wanted - set(known):
        p.error(f"--rows: unknown {sorted(wanted - set(known))}; expected some of {known}")
    rows = tuple(r for r in ROWS if r[0] in wanted)
    from recipe import default_cache  # tools/recipe.py

    cache = args.cache or default_cache()
    args.init = args.init or cache / "runs" / "compact_ft" / "model.safetensors"
    if not args.table_only:
        for split in ("train", "test"):
            if not (cache / "synthrooms" / split / "synthrooms.json").is_file():
                print(f"ablations: error: {cache / 'synthrooms' / split / 'synthrooms.json'} does not exist "
                      "(the recipe's data step makes it: tools/recipe.py --steps data)",
                      file=sys.stderr)
                return 2
        if not args.init.is_file():
            print(f"ablations: error: {args.init} does not exist (the recipe's stage-2 model; give --init)",
                  file=sys.stderr)
            return 2
        with ThreadPoolExecutor(args.parallel) as pool:
            list(pool.map(lambda row: _train(cache, row[0], row[1], SEEDS[0], args), rows))
            list(pool.map(lambda row: _evaluate(cache, row[0], args.device), rows))
    first = {row: _figures(cache, row) for row, _, _ in rows
             if (cache / "ablations" / row / "eval_test" / "report.json").is_file()}
    if "full" not in first:
        print("ablations: error: the full row has no evaluation yet", file=sys.stderr)
        return 2
    pair = ["full", closest_row(first)] if len(first) > 1 else ["full"]
    kinds = {row: kind for row, kind, _ in ROWS}
    if not args.table_only:
        with ThreadPoolExecutor(args.parallel) as pool:
            list(pool.map(lambda row: _train(cache, row, kinds[row], SEEDS[1], args), pair))
            list(pool.map(lambda row: _evaluate(cache, run_name(row, SEEDS[1]), args.device), pair))
    seeds = {row: [first[row]["mAP"]] for row in first}
    for row in pair:
        name = run_name(row, SEEDS[1])
        if (cache / "ablations" / name / "eval_test" / "report.json").is_file():
            seeds[row].append(_figures(cache, name)["mAP"])
    args.out.mkdir(parents=True, exist_ok=True)
    shared = pp_on_shared_objects(cache) if {"full", "heatmap"} <= set(first) else None
    ran_from = json.loads((cache / "ablations" / "full" / "config.json").read_text())["init_from"]
    summary = {"iters": args.iters, "init": ran_from, "rows": first, "seeds": seeds,
               "seed_pair": pair, "paper_mAP": PAPER_MAP, "paper_pp_px": PAPER_PP_PX,
               "pp_px_shared_objects": shared}
    (args.out / "ablations.json").write_text(json.dumps(summary, indent=1) + "\n")
    text = (f"Ablations: each row {args.iters} iterations of the default stage (config/train_default.yaml) from "
            f"the same weights, only its part changed; SynthRooms test split (200 scenes, ground-truth gravity); "
            f"seeds {SEEDS} for {' and '.join(pair)} (tools/ablations.py).\n\n" + _table(first, seeds))
    if shared is not None and shared["objects"]:
        text += (f"\nPerspective points on the same {shared['objects']} GT objects (detected by both, same class, "
                 f"2D IoU >= 0.5): templates (full) {shared['full']:.1f} px, heatmaps {shared['heatmap']:.1f} px "
                 f"(paper: {PAPER_PP_PX['full']} vs {PAPER_PP_PX['heatmap']} px).\n")
    (args.out / "ablations.md").write_text(text)
    _plot(first, seeds, args.out / "ablations.png")
    if {"full", "heatmap"} <= set(first):
        _heatmap_figure(cache, args.out / "heatmap_vs_template.png")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

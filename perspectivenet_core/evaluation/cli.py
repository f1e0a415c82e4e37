"""``perspectivenet-eval``: evaluate a results JSON, or a checkpoint, against Omni3D-style ground truth.

    perspectivenet-eval --gt GT.json --pred PRED.json --out DIR [--protocol coop|omni3d]
    perspectivenet-eval --gt GT.json --checkpoint MODEL.safetensors --out DIR [--gravity gt|model]

``--protocol coop`` (default): the paper's protocol, our 30 classes (evaluator.py).
``--protocol omni3d``: Omni3D's own, on an Omni3D file: its ignore rules, the file's own
categories, bbox2D_trunc, oriented-box IoU (omni3d_protocol.py); its "Omni3D AP3D" is the
figure comparable with Cube R-CNN's published ones.

Writes DIR/report.json, DIR/report.md, DIR/pr_curves.png, DIR/pp_error_hist.png (and, with
--checkpoint, DIR/predictions.json). Errors are printed as one line; exit status 2.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import configure_cli_logging
from .evaluator import PROTOCOLS, EvalConfig, evaluate
from .omni3d_protocol import Omni3DFilter
from .predictions import category_resolver, read_predictions, write_predictions
from .report import write_report

PREDICTIONS_JSON = "predictions.json"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="perspectivenet-eval", description=__doc__.split("\n\n")[0])
    p.add_argument("--gt", required=True, type=Path, help="ground truth: an Omni3D-style JSON")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--pred", type=Path, help="results JSON (list of detections)")
    src.add_argument("--checkpoint", type=Path, help="a PerspectiveNet .safetensors checkpoint to run")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--root", type=Path, default=None, help="image root (default: the GT JSON's folder)")
    p.add_argument("--bbox-format", choices=("xyxy", "xywh"), default="xyxy",
                   help="layout of 'bbox' in --pred: ours (x1,y1,x2,y2) or COCO/Omni3D's (x,y,w,h)")
    p.add_argument("--gravity", choices=("gt", "model"), default="gt",
                   help="--checkpoint: camera pitch/roll from the ground truth, or the model's camera head")
    p.add_argument("--device", default="cpu", help="--checkpoint: cpu, cuda, cuda:N or auto")
    p.add_argument("--score-threshold", type=float, default=None, help="--checkpoint: detection score threshold")
    p.add_argument("--protocol", choices=PROTOCOLS, default="coop",
                   help="coop: the paper's (our 30 classes, default); omni3d: Omni3D's own on an Omni3D file "
                        "(its filter, its categories, bbox2D_trunc, oriented-box IoU)")
    p.add_argument("--omni3d-visibility-thres", type=float, default=Omni3DFilter.visibility_thres,
                   help="--protocol omni3d: GT with 0 <= visibility <= this is ignored (configs/Base.yaml: 1/3; "
                        "cubercnn's config.py default: 0.5)")
    p.add_argument("--omni3d-truncation-thres", type=float, default=Omni3DFilter.truncation_thres,
                   help="--protocol omni3d: GT with truncation >= this is ignored (configs/Base.yaml: 1/3)")
    p.add_argument("--omni3d-categories", nargs="+", default=(), metavar="NAME",
                   help="--protocol omni3d: score only these categories, as cubercnn's DATASETS.CATEGORY_NAMES "
                        "(default: every category of the file)")
    p.add_argument("--iou-threshold", type=float, default=0.15, help="main 3D IoU threshold (default 0.15)")
    p.add_argument("--min-visibility", type=float, default=0.0, help="GT below this visibility is ignored")
    p.add_argument("--max-truncation", type=float, default=1.0, help="GT above this truncation is ignored")
    p.add_argument("--skip-unknown-categories", action="store_true",
                   help="--pred: count and skip records of categories our 30 classes lack (as the GT reader does) "
                        "instead of failing")
    p.add_argument("--no-merge-bins", action="store_true", help="keep recycle_bin and garbage_bin apart")
    p.add_argument("--method", default=None, help="row label of the Table 1 layout")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    return p


def _gt_categories(path: Path) -> dict[int, str]:
    """The GT file's ``{category_id: name}`` (for results records that carry only category_id)."""
    data = json.loads(path.read_text())
    return {int(c["id"]): str(c["name"]) for c in data.get("categories", []) if isinstance(c, dict)}


def _run_checkpoint(args: argparse.Namespace, gt: list, root: Path) -> dict:
    from tqdm import tqdm

    from ..predictor import Predictor

    predictor = Predictor.from_checkpoint(args.checkpoint, device=args.device, score_threshold=args.score_threshold)
    detections = {}
    for rec in tqdm(gt, desc="predict", unit="img", file=sys.stderr, disable=None):
        image = rec.load_image(root)
        if args.gravity == "gt":
            detections[rec.image_id] = predictor.predict(image, rec.K, pitch=rec.pitch, roll=rec.roll)
        else:
            detections[rec.image_id] = predictor.predict(image, rec.K)
    write_predictions(args.out / PREDICTIONS_JSON, list(detections), list(detections.values()))
    return detections


def run(args: argparse.Namespace) -> dict:
    """Evaluate as the parsed arguments say; returns the report dict."""
    from ..data.omni3d_json import read_dataset

    omni3d = args.protocol == "omni3d"
    if omni3d and args.no_merge_bins:
        raise ValueError("--no-merge-bins applies to --protocol coop only (omni3d never merges classes)")
    cfg = EvalConfig(iou_threshold=args.iou_threshold, min_visibility=args.min_visibility,
                     max_truncation=args.max_truncation, merge_classes=not args.no_merge_bins,
                     protocol=args.protocol, omni3d_filter=Omni3DFilter(
                         visibility_thres=args.omni3d_visibility_thres, truncation_thres=args.omni3d_truncation_thres,
                         category_names=tuple(args.omni3d_categories)))
    root = args.root if args.root is not None else args.gt.parent
    gt = read_dataset(args.gt, root=root, categories="dataset" if omni3d else "ours")
    categories = _gt_categories(args.gt)
    dataset_categories = list(categories.values()) if omni3d else None
    args.out.mkdir(parents=True, exist_ok=True)
    if args.checkpoint is not None:
        predictions = _run_checkpoint(args, gt, root)
        source = {"checkpoint": str(args.checkpoint), "gravity": args.gravity,
                  "predictions": str(args.out / PREDICTIONS_JSON)}
        if omni3d:  # our classes without a counterpart in the data set are not scored
            resolve = category_resolver(dataset_categories)
            skipped = Counter(n for d in predictions.values() for n in d.class_names if resolve(n) is None)
            predictions = {i: d.select(np.array([resolve(n) is not None for n in d.class_names], dtype=bool))
                           for i, d in predictions.items()}
            source["skipped_unknown_categories"] = dict(sorted(skipped.items()))
    else:
        skipped = Counter() if args.skip_unknown_categories else None
        predictions = read_predictions(args.pred, gt, bbox_format=args.bbox_format, categories=categories,
                                       skipped=skipped, dataset_categories=dataset_categories)
        source = {"predictions": str(args.pred), "bbox_format": args.bbox_format}
        if skipped is not None:
            source["skipped_unknown_categories"] = dict(sorted(skipped.items()))
    start = time.perf_counter()
    report = evaluate(gt, predictions, cfg, dataset_categories=dataset_categories)
    report["meta"] = {"ground_truth": str(args.gt), **source, "evaluation_s": round(time.perf_counter() - start, 3),
                      "created": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    method = args.method or (args.checkpoint.stem if args.checkpoint is not None else args.pred.stem)
    write_report(report, args.out, method=method, plots=not args.no_plots)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    configure_cli_logging()
    try:
        report = run(args)
    except KeyboardInterrupt:
        print("perspectivenet-eval: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # one line for the user; --debug shows the traceback
        if args.debug:
            raise
        message = " ".join(str(e).split()) or type(e).__name__
        print(f"perspectivenet-eval: error: {message}", file=sys.stderr)
        return 2
    main_ = report["main"]
    omni = report["omni3d"]["summary"]
    mAP = "—" if main_["mAP"] is None else f"{100 * main_['mAP']:.2f}"
    ap3d = "—" if omni["AP3D"] is None else f"{100 * omni['AP3D']:.2f}"
    if args.protocol == "omni3d":
        ap2d = "—" if omni["AP2D"] is None else f"{100 * omni['AP2D']:.2f}"
        print(f"protocol omni3d: Omni3D AP3D {ap3d} %, AP2D {ap2d} %; report in {args.out}")
    else:
        print(f"{main_['metric']} mAP (main classes) {mAP} %, Omni3D AP3D {ap3d} %; report in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

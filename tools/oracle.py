"""The oracle study (perspectivenet_core.evaluation.oracle) of a model's predictions on a test split.

    tools/oracle.py --gt SPLIT.json --pred predictions.json [--pred-learned-camera predictions.json]
        [--out FOLDER] [--label NAME]

``--pred``: predictions made with the ground truth's camera pitch and roll (``perspectivenet-eval
--checkpoint M --gravity gt`` writes them as ``predictions.json``); ``--pred-learned-camera``: the
same model with its own camera head (``--gravity model``), reported as its own row. Writes
``oracle.json`` and ``oracle.md`` into ``--out`` and prints the table.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--gt", type=Path, required=True)
    p.add_argument("--pred", type=Path, required=True)
    p.add_argument("--pred-learned-camera", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None)
    p.add_argument("--label", default=None, help="the model's name in the output (default: --pred's folder)")
    args = p.parse_args(argv)
    from perspectivenet_core.data.omni3d_json import read_dataset
    from perspectivenet_core.evaluation.oracle import camera_row, markdown_table, oracle_study
    from perspectivenet_core.evaluation.predictions import read_predictions

    gt = read_dataset(args.gt, root=args.gt.parent)
    rows = oracle_study(gt, read_predictions(args.pred, gt))
    if args.pred_learned_camera is not None:
        rows["predicted, learned camera"] = camera_row(gt, read_predictions(args.pred_learned_camera, gt))
    table = markdown_table(rows)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        label = args.label or args.pred.parent.name
        (args.out / "oracle.json").write_text(json.dumps({"model": label, "gt": str(args.gt), "rows": rows},
                                                         indent=1) + "\n")
        (args.out / "oracle.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())

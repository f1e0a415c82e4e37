"""The generated results tables of ``docs/results.md`` and ``README.md`` (``make results``).

    tools/results_tables.py [--check]

The figures between ``<!-- results -->`` and ``<!-- /results -->`` in ``docs/results.md``, and
between ``<!-- results-summary -->`` and ``<!-- /results-summary -->`` in ``README.md``, are
rendered from the stored files alone: the evaluation reports ``docs/results/<split>/report.json``
(written by the recipe's ``eval,publish`` steps) and ``docs/results/sample_bag.json`` (written by
``tools/demo.py --record-results``). ``make results`` rewrites both blocks after recording the
sample bag; ``--check`` only says whether the checkout's blocks are current (exit 1 if not).
Everything outside the markers is written by hand.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from ablations import PAPER_MAP, PAPER_PP_PX

REPO = Path(__file__).resolve().parents[1]
RESULTS_DIR = REPO / "docs" / "results"
RESULTS_MD = REPO / "docs" / "results.md"
README = REPO / "README.md"
#: Report folders of the accuracy table: (folder, row label).
SPLITS = (
    ("test", "test (200 scenes, 640×480), GT gravity — Table 1 \"w/ cam\""),
    ("test_learned_camera", "test, learned camera — Table 1 \"w/o cam\" (exact oriented-box IoU)"),
    ("test_730x530", "test_730x530 (100 scenes, camera size unseen in training), GT gravity"),
    ("val", "val (200 scenes, model selection), GT gravity"),
)
#: The paper's Table 1 columns, in its order.
TABLE1_CLASSES = ("bed", "chair", "sofa", "table", "desk", "toilet", "bin", "sink", "shelf", "lamp")


def load_reports(results_dir: Path = RESULTS_DIR) -> dict[str, dict]:
    """``{split: report.json}`` for every split of :data:`SPLITS` (a missing report is an error naming it)."""
    reports = {}
    for split, _ in SPLITS:
        path = results_dir / split / "report.json"
        if not path.is_file():
            raise FileNotFoundError(f"no evaluation report {path}: run the recipe's eval,publish steps first")
        reports[split] = json.loads(path.read_text())
    return reports


def _pct(value) -> str:
    return "—" if value is None else f"{100 * value:.2f}"


def _mean(errors: dict, key: str, spec: str = ".1f") -> str:
    return format(errors[key]["mean"], spec)


def _camera(report: dict) -> str:
    camera = report.get("camera")
    if not camera or report.get("meta", {}).get("gravity") != "model":  # errors of the learned camera only
        return "—"
    return f"{camera['pitch_deg']['mean']:.1f}° / {camera['roll_deg']['mean']:.1f}°"


def accuracy_row(label: str, report: dict) -> str:
    """One row of the accuracy table (AP in %, errors over the 2D IoU ≥ 0.5 matches)."""
    e = report["errors"]["match_2d@0.5"]
    cells = [label, _pct(report["main"]["mAP"]), _pct(report["main"]["mAP_all"]),
             _pct(report["ap3d@0.25"]["main_mAP"]), _pct(report["ap3d@0.5"]["main_mAP"]),
             _pct(report["ap2d@0.5"]["mAP"]), _pct(report["omni3d"]["summary"]["AP3D"]),
             f"{_mean(e, 'pp_px')} / {e['pp_px']['median']:.1f}", _mean(e, "pp_px_sym"),
             _mean(e, "pp_rel_diag", ".3f"), f"{_mean(e, 'yaw_deg')} / {_mean(e, 'yaw_deg_sym')}", _camera(report)]
    return "| " + " | ".join(cells) + " |"


def table1_row(label: str, report: dict) -> str:
    """The paper's Table 1 layout: AP3D@0.15 of the ten main classes and their mean (%)."""
    per_class = report["ap3d@0.15"]["main_classes"]
    return "| " + " | ".join([label] + [_pct(per_class.get(c)) for c in TABLE1_CLASSES]
                             + [_pct(report["main"]["mAP"])]) + " |"


def sample_bag_line(sample: dict) -> str:
    """The sample bag's figures (``make results``), in one sentence."""
    return (f"**Sample bag** (`make results`: the shipped model on `data/sample_bag/`, {sample['frames']} frames, "
            f"score threshold {sample['score_threshold']:g}, learned camera; `docs/results/sample_bag.json`): "
            f"{sample['detections']} detections, mAP@0.15 {100 * sample['mAP']:.1f} % (main classes), "
            f"{100 * sample['mAP_all']:.1f} % (all), perspective-point error {sample['pp_error_px_mean']:.1f} px "
            f"over {sample['matched_pairs']} matches.")


def results_block(reports: dict[str, dict], sample: dict) -> str:
    """The generated part of ``docs/results.md``: accuracy table, Table 1 layout, 3D errors, sample bag."""
    header = ("| split | mAP@0.15 (10 main) | mAP@0.15 (all) | AP@0.25 | AP@0.5 | AP2D@0.5 | Omni3D AP3D "
              "| PP px fixed order (mean / median) | PP px symmetry-aware | PP / 2D diagonal "
              "| yaw ° fixed / sym.-aware | pitch / roll error |")
    lines = ["**Accuracy on the SynthRooms test splits** (score threshold 0.05; `docs/results/<split>/report.md`, "
             "per-class AP of every class there; AP in %, errors over the 2D IoU ≥ 0.5 matches):", "",
             header, "|" + "---|" * 12]
    lines += [accuracy_row(label, reports[split]) for split, label in SPLITS]
    lines += ["", "Table 1 layout (test, AP3D@0.15 %):", "",
              "| | " + " | ".join(TABLE1_CLASSES) + " | mAP |", "|" + "---|" * (len(TABLE1_CLASSES) + 2),
              table1_row("GT gravity", reports["test"]), table1_row("learned camera", reports["test_learned_camera"])]
    e = reports["test"]["errors"]["match_2d@0.5"]
    lines += ["", f"3D errors of 2D-matched detections (test, {e['n_pairs']:,} pairs): centre "
              f"{e['center_m']['mean']:.2f} m mean ({e['center_m']['median']:.2f} median), distance "
              f"{100 * e['distance_rel']['mean']:.1f} % relative, size {e['size_m']['mean']:.3f} m, yaw "
              f"{e['yaw_deg']['mean']:.0f}° mean and {e['yaw_deg']['median']:.0f}° median "
              f"({e['yaw_deg_sym']['mean']:.0f}° / {e['yaw_deg_sym']['median']:.0f}° symmetry-aware). The projected "
              f"centre is the best point ({e['pp_px_per_point'][0]:.0f} px); the eight corners are "
              f"{min(e['pp_px_per_point'][1:]):.0f}–{max(e['pp_px_per_point'][1:]):.0f} px off.",
              "", sample_bag_line(sample)]
    return "\n".join(lines)


def summary_block(reports: dict[str, dict], sample: dict) -> str:
    """The README's short table: SynthRooms test with both gravity sources beside the paper's figures."""
    gt, cam = reports["test"], reports["test_learned_camera"]
    e_gt, e_cam = gt["errors"]["match_2d@0.5"], cam["errors"]["match_2d@0.5"]
    rows = [
        ("mAP@0.15, 10 main classes (%)", _pct(gt["main"]["mAP"]), _pct(cam["main"]["mAP"]),
         f"{PAPER_MAP['full']:.2f}"),
        ("AP2D@0.5 (%)", _pct(gt["ap2d@0.5"]["mAP"]), _pct(cam["ap2d@0.5"]["mAP"]), "—"),
        ("perspective-point error (px, symmetry-aware)", _mean(e_gt, "pp_px_sym"), _mean(e_cam, "pp_px_sym"),
         f"{PAPER_PP_PX['full']:.2f}"),
        ("yaw error (°, symmetry-aware)", _mean(e_gt, "yaw_deg_sym"), _mean(e_cam, "yaw_deg_sym"), "—"),
        ("camera pitch / roll error", "—", _camera(cam), "—"),
    ]
    lines = ["| figure | SynthRooms test, GT gravity (\"w/ cam\") | SynthRooms test, learned camera (\"w/o cam\") "
             "| paper, SUN RGB-D (Table 3 full model; PP error §4.4) |", "|---|---|---|---|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    lines += ["", f"Sample bag (`make demo`, {sample['frames']} frames, learned camera): mAP@0.15 "
              f"{100 * sample['mAP']:.1f} %, perspective-point error {sample['pp_error_px_mean']:.1f} px."]
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str, *, path: Path) -> str:
    """``text`` with what lies between ``<!-- name -->`` and ``<!-- /name -->`` replaced by ``body``."""
    pattern = re.compile(rf"^(<!-- {re.escape(name)} -->\n)(?:.*?\n)?(<!-- /{re.escape(name)} -->)$", re.S | re.M)
    if len(pattern.findall(text)) != 1:
        raise ValueError(f"{path}: expected one <!-- {name} --> ... <!-- /{name} --> block")
    return pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)


def rendered(results_dir: Path = RESULTS_DIR, results_md: Path = RESULTS_MD, readme: Path = README) -> dict[Path, str]:
    """``{file: its text with the blocks re-rendered}`` from the stored reports."""
    reports = load_reports(results_dir)
    sample = json.loads((results_dir / "sample_bag.json").read_text())
    return {results_md: replace_block(results_md.read_text(), "results", results_block(reports, sample),
                                      path=results_md),
            readme: replace_block(readme.read_text(), "results-summary", summary_block(reports, sample), path=readme)}


def write_tables(**paths: Path) -> list[Path]:
    """Rewrite the blocks in place; returns the files that changed."""
    changed = []
    for path, text in rendered(**paths).items():
        if path.read_text() != text:
            path.write_text(text)
            changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="tools/results_tables.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--check", action="store_true", help="only check that the blocks are current (exit 1 if not)")
    args = p.parse_args(argv)
    if args.check:
        stale = [str(path) for path, text in rendered().items() if path.read_text() != text]
        print("stale: " + ", ".join(stale) if stale else "results tables are current")
        return 1 if stale else 0
    for path in write_tables():
        print(f"[results] rewrote the generated tables in {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

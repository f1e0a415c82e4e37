"""The figures of tools/gpu_run.py (``make gpu-run``): test figures from a report, the device's name, summary.md."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterator


def report_figures(report_json: Path) -> dict[str, float]:
    """The README's test figures from an evaluation report (AP as fractions; errors over the 2D matches)."""
    report = json.loads(report_json.read_text())
    errors = report["errors"]["match_2d@0.5"]
    return {"mAP@0.15": report["main"]["mAP"], "mAP_all@0.15": report["main"]["mAP_all"],
            "AP2D@0.5": report["ap2d@0.5"]["main_mAP"], "pp_px_sym_mean": errors["pp_px_sym"]["mean"],
            "pp_px_mean": errors["pp_px"]["mean"], "yaw_deg_sym_mean": errors["yaw_deg_sym"]["mean"],
            "matched_pairs": errors["n_pairs"], "images": report["counts"]["images"]}


def device_name(device: str) -> str:
    import platform

    import torch

    if device.startswith("cuda"):
        return torch.cuda.get_device_name(torch.device(device))
    return f"{platform.processor() or platform.machine()} CPU, {os.cpu_count()} cores"


def summary_markdown(summary: dict[str, Any]) -> str:
    """``summary.md``: the steps (budget, wall time, status) and every figure, one table each."""
    lines = [f"# gpu-run on {summary['device_name']} ({summary['device']}, torch {summary['torch']})", "",
             f"Total wall time {summary['wall_s_total']:.0f} s (step budgets {summary['budget_s_total']} s)"
             + (" — toy scale" if summary["toy"] else ""), "",
             "| step | budget s | wall s | status |", "|---|---|---|---|"]
    lines += [f"| {name} | {s['budget_s']} | {s['wall_s']:.1f} | {s['status']} |"
              for name, s in summary["steps"].items()]
    lines += ["", "| figure | value |", "|---|---|"]
    lines += [f"| {key} | {_fmt(value)} |" for key, value in _flatten(summary["figures"])]
    return "\n".join(lines) + "\n"


def _flatten(tree: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(tree, dict):
        for key, value in tree.items():
            yield from _flatten(value, f"{prefix}.{key}" if prefix else str(key))
    else:
        yield prefix, tree


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)

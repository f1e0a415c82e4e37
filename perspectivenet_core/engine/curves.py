"""Learning curves from a run's ``log.jsonl`` (or the logs of consecutive runs) → PNG (matplotlib, headless)."""
from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

#: Curves are smoothed with a running mean over this many logged steps (raw values drawn faintly).
SMOOTH_WINDOW = 20


def read_log(path: str | Path) -> tuple[list[dict], list[dict]]:
    """``(train records, validation records)`` of a log file; a line that is not JSON is an error naming it."""
    train, val = [], []
    for n, line in enumerate(Path(path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"{path}:{n}: not a JSON log line ({err})") from err
        (val if rec.get("split") == "val" else train).append(rec)
    return train, val


def _smooth(values: list[float], window: int) -> list[float]:
    out, acc = [], 0.0
    for i, v in enumerate(values):
        acc += v
        if i >= window:
            acc -= values[i - window]
        out.append(acc / min(i + 1, window))
    return out


def read_stages(log_paths: Sequence[str | Path]) -> tuple[list[dict], list[dict], list[int]]:
    """The logs of consecutive runs (a fine-tuning run after the one it started from) as one history.

    Each run's iterations are shifted by the last iteration of the runs before it.

    Returns:
        ``(train records, validation records, the iteration where each later run starts)``.
    """
    train, val, starts, offset = [], [], [], 0
    for n, path in enumerate(log_paths):
        run_train, run_val = read_log(path)
        if n:
            starts.append(offset)
        train += [{**r, "iter": r["iter"] + offset} for r in run_train]
        val += [{**r, "iter": r["iter"] + offset} for r in run_val]
        offset += max((r["iter"] for r in run_train), default=0)
    return train, val, starts


def plot_curves(log_path: str | Path | Sequence[str | Path], out_png: str | Path,
                val_points: Sequence[dict] = ()) -> Path:
    """Draw total and per-term training losses (log scale), validation metrics and the learning rate.

    ``log_path`` may be a list of the logs of consecutive runs (:func:`read_stages`); a dotted
    vertical line marks where each later run starts. ``val_points`` are extra validation
    records (``{"iter": …, "<metric>": …}``, iterations of the joined history), e.g. each
    run's final evaluation, drawn with the logged ones.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = [log_path] if isinstance(log_path, (str, Path)) else list(log_path)
    train, val, starts = read_stages(paths)
    val = sorted(val + [dict(r) for r in val_points], key=lambda r: r["iter"])
    fig, (ax_loss, ax_val) = plt.subplots(1, 2, figsize=(14, 6.5))
    for ax in (ax_loss, ax_val):
        for n, start in enumerate(starts):
            ax.axvline(start, color="grey", ls=":", lw=1.0)
            ax.annotate(f"run {n + 2} starts", (start, 1.0), xycoords=("data", "axes fraction"), fontsize=7,
                        ha="left", va="top", color="grey")
    colours = plt.get_cmap("tab20").colors
    if train:
        its = [r["iter"] for r in train]
        keys = ["loss"] + sorted({k for r in train for k in r if k.startswith("loss_")})
        for n, key in enumerate(keys):
            ys = [r.get(key, float("nan")) for r in train]
            colour = "black" if key == "loss" else colours[n % len(colours)]
            ax_loss.plot(its, _smooth(ys, SMOOTH_WINDOW), label=key, color=colour, lw=2.0 if key == "loss" else 1.0)
            ax_loss.plot(its, ys, color=colour, alpha=0.15, lw=0.5)
        if all(r.get("loss", 0) > 0 for r in train):
            ax_loss.set_yscale("log")
        ax_lr = ax_loss.twinx()
        ax_lr.plot(its, [r["lr"] for r in train], "k--", lw=0.8)
        ax_lr.set_ylabel("learning rate (dashed)")
        ax_loss.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4)
    ax_loss.set_xlabel("iteration")
    ax_loss.set_ylabel(f"training loss (running mean of {SMOOTH_WINDOW})")
    ax_loss.set_title("training")
    if val:
        its = [r["iter"] for r in val]
        keys = sorted({k for r in val for k in r if k not in ("iter", "split")})
        losses, scores = ([k for k in keys if k.startswith("val_loss")],
                          [k for k in keys if not k.startswith("val_loss")])
        for n, key in enumerate(losses):
            ax_val.plot(its, [r.get(key, float("nan")) for r in val], marker="o", ms=3, label=key,
                        color="black" if key == "val_loss" else colours[n % len(colours)])
        ax_val.set_ylabel("validation loss")
        if scores:
            ax_ap = ax_val.twinx()
            for key in scores:
                ax_ap.plot(its, [r.get(key, float("nan")) for r in val], marker="s", ls=":", label=key)
            ax_ap.set_ylim(0, 1)
            ax_ap.set_ylabel("AP (dotted)")
            ax_ap.legend(fontsize=7, loc="lower right")
        if losses:
            ax_val.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4)
    else:
        ax_val.text(0.5, 0.5, "no validation runs", ha="center", va="center", transform=ax_val.transAxes)
    ax_val.set_xlabel("iteration")
    ax_val.set_title("validation")
    fig.tight_layout()
    out_png = Path(out_png)
    fig.savefig(out_png, dpi=100)
    plt.close(fig)
    return out_png

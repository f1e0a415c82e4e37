"""Statistics of a data set, to compare SynthRooms with SUN RGB-D (``perspectivenet-synth --stats``).

Reads any Omni3D-style JSON that :func:`~perspectivenet_core.data.omni3d_json.read_dataset`
reads (ours, or SUN RGB-D converted to Omni3D's format), so the same command gives
both sides of the comparison. Non-ignored objects only.

Convention: object distance = Euclidean distance from the camera centre to the Box3D
centre (metres); object pixel size = ``sqrt(w · h)`` of its tight 2D box (pixels,
in the image's own resolution).
"""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np

from ...categories import CLASSES

#: Percentiles printed for each distribution.
PERCENTILES = (5, 25, 50, 75, 95)


def find_json(path: str | Path) -> Path:
    """The JSON of a data set: ``path`` itself, or the single ``*.json`` in the folder ``path``."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such file or folder")
    found = sorted(path.glob("*.json"))
    if len(found) != 1:
        raise ValueError(f"{path}: expected exactly one .json data set in the folder; found {len(found)}")
    return found[0]


def dataset_stats(json_path: str | Path) -> dict:
    """Distributions of a data set: per-object distance and pixel size, objects per image, class counts."""
    from ..omni3d_json import read_dataset

    records = read_dataset(find_json(json_path))
    distance, pixel_size, per_image = [], [], []
    classes: Counter = Counter()
    for rec in records:
        objs = [o for o in rec.objects if not o.ignore]
        per_image.append(len(objs))
        for o in objs:
            distance.append(float(np.linalg.norm(o.box3d[:3])))
            w, h = o.box2d[2] - o.box2d[0], o.box2d[3] - o.box2d[1]
            pixel_size.append(float(np.sqrt(max(w, 0.0) * max(h, 0.0))))
            classes[o.category] += 1
    return {
        "images": len(records), "objects": int(sum(per_image)),
        "distance_m": distance, "pixel_size_px": pixel_size, "objects_per_image": per_image,
        "class_counts": {c: classes.get(c, 0) for c in CLASSES},
    }


def summary(stats: dict) -> dict:
    """Percentiles and means of the distributions (JSON-serialisable)."""
    out: dict = {"images": stats["images"], "objects": stats["objects"]}
    for key in ("distance_m", "pixel_size_px", "objects_per_image"):
        v = np.asarray(stats[key], dtype=np.float64)
        out[key] = ({"mean": float(v.mean()), **{f"p{q}": float(np.percentile(v, q)) for q in PERCENTILES}}
                    if len(v) else None)
    total = max(stats["objects"], 1)
    out["class_share"] = {c: n / total for c, n in stats["class_counts"].items()}
    return out


def plot(stats: dict, path: str | Path, title: str = "") -> Path:
    """Four panels (distance, pixel size, objects per image, class frequencies) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(13, 9))
    ax[0, 0].hist(stats["distance_m"], bins=40, color="#4c72b0")
    ax[0, 0].set(title="object distance (camera to box centre)", xlabel="m", ylabel="objects")
    ax[0, 1].hist(stats["pixel_size_px"], bins=40, color="#55a868")
    ax[0, 1].set(title="object pixel size sqrt(w·h) of the 2D box", xlabel="px", ylabel="objects")
    counts = stats["objects_per_image"]
    ax[1, 0].hist(counts, bins=np.arange(0, max(counts, default=0) + 2) - 0.5, color="#c44e52")
    ax[1, 0].set(title="objects per image", xlabel="objects", ylabel="images")
    names = list(stats["class_counts"])
    ax[1, 1].barh(names, [stats["class_counts"][n] for n in names], color="#8172b2")
    ax[1, 1].invert_yaxis()
    ax[1, 1].tick_params(axis="y", labelsize=7)
    ax[1, 1].set(title="class frequencies", xlabel="objects")
    fig.suptitle(title or f"{stats['images']} images, {stats['objects']} objects")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def print_and_plot(source: str | Path, plot_path: str | Path | None = None) -> Path:
    """Print the summary as JSON and write the plot (default ``stats.png`` beside the data set's JSON)."""
    json_path = find_json(source)
    stats = dataset_stats(json_path)
    print(json.dumps(summary(stats), indent=1))
    out = plot(stats, plot_path or json_path.parent / "stats.png", title=f"{json_path.name}: "
               f"{stats['images']} images, {stats['objects']} objects")
    print(f"wrote {out}")
    return out

"""A picture grid of SynthRooms renders: the same seeds from two generated sets, side by side.

    tools/render_grid.py --before DIR --after DIR --out docs/results/renders_before_after.jpg
        [--scenes 4] [--width 320] [--labels "before" "after"]

``DIR`` is a folder that ``perspectivenet-synth`` wrote (``synthrooms.json`` and ``images/``),
for example the same seeds generated at two commits of the renderer. Row ``i`` shows scene
``i`` of the first set and the scene with the same image id from the second, each scaled to
``--width`` pixels and labelled; written as JPEG (quality 85) to keep the file small.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _images(folder: Path) -> dict[int, Path]:
    """Image id → image file of a generated set."""
    from perspectivenet_core.data.omni3d_json import read_dataset

    meta = folder / "synthrooms.json"
    if not meta.is_file():
        raise FileNotFoundError(f"{folder}: no synthrooms.json (not a folder perspectivenet-synth wrote)")
    return {rec.image_id: folder / rec.file_name for rec in read_dataset(meta)}


def _tile(path: Path, width: int, label: str) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path))
    if img is None:
        raise ValueError(f"{path}: not a readable image")
    img = cv2.resize(img, (width, round(img.shape[0] * width / img.shape[1])), interpolation=cv2.INTER_AREA)
    cv2.putText(img, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(img, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def grid(before: Path, after: Path, scenes: int, width: int, labels: tuple[str, str]) -> np.ndarray:
    """(rows × 2 tiles) BGR image of the first ``scenes`` ids the two sets share."""
    a, b = _images(before), _images(after)
    ids = sorted(set(a) & set(b))[:scenes]
    if not ids:
        raise ValueError(f"{before} and {after} share no image id (generate the same seeds in both)")
    rows = [np.hstack([_tile(a[i], width, f"{labels[0]} {i}"), _tile(b[i], width, f"{labels[1]} {i}")]) for i in ids]
    return np.vstack(rows)


def main(argv: list[str] | None = None) -> int:
    import cv2

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], prog="tools/render_grid.py")
    p.add_argument("--before", type=Path, required=True)
    p.add_argument("--after", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--scenes", type=int, default=4)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--labels", nargs=2, default=("before", "after"))
    args = p.parse_args(argv)
    image = grid(args.before, args.after, args.scenes, args.width, tuple(args.labels))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), image, [cv2.IMWRITE_JPEG_QUALITY, 85]):
        raise OSError(f"{args.out}: could not write the image")
    print(f"wrote {args.out} ({image.shape[1]}x{image.shape[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

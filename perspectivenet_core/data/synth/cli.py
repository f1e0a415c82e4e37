"""``perspectivenet-synth``: generate a SynthRooms data set (Omni3D JSON and/or an MCAP bag).

    perspectivenet-synth --out DIR --num N --seed S [--size WxH] [--format json|bag|both]
                         [--workers W] [--preview K]
    perspectivenet-synth --stats DIR_OR_JSON [--plot PNG]

Output layout in DIR: ``synthrooms.json`` with ``images/``, ``depth/``, ``masks/``
(format json), ``bag/`` (a rosbag2 MCAP directory; format bag), ``preview/`` (K
PNGs with the ground truth drawn). Scene i has seed ``S + i`` (and image id
``S + i``): give train / val / test splits disjoint seed ranges, e.g. train
``--seed 0 --num 10000``, val ``--seed 1000000 --num 500``.
``--stats`` prints and plots the distributions of a written data set (see stats.py).
Errors (bad arguments, a non-empty or unwritable output folder) end with a one-line
message naming the argument or path, exit status 2.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ... import configure_cli_logging
from .config import SynthConfig

JSON_NAME = "synthrooms"
BAG_DIR, PREVIEW_DIR = "bag", "preview"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH (e.g. 640x480); got {text!r}") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError(f"width and height must be >= 16; got {text!r}")
    return w, h


def _non_negative(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer; got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0; got {v}")
    return v


def _positive(text: str) -> int:
    v = _non_negative(text)
    if v == 0:
        raise argparse.ArgumentTypeError("must be >= 1; got 0")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="perspectivenet-synth",
                                description="Generate SynthRooms scenes with 3D ground truth.",
                                epilog="Scene i uses seed S + i: use disjoint seed ranges for data splits.")
    p.add_argument("--out", type=Path, help="output folder (created; must be empty or absent)")
    p.add_argument("--num", type=_positive, help="number of scenes")
    p.add_argument("--seed", type=_non_negative, default=0, help="seed of the first scene (default 0)")
    p.add_argument("--size", type=_size, default=None, help="image size WxH (default: each sensor's native size)")
    p.add_argument("--format", choices=("json", "bag", "both"), default="json", help="output format (default json)")
    p.add_argument("--workers", type=_positive, default=os.cpu_count() or 1, help="processes (default: all cores)")
    p.add_argument("--preview", type=_non_negative, default=0,
                   help="write PNGs of the first K scenes with ground truth")
    p.add_argument("--stats", type=Path, metavar="DIR_OR_JSON", help="print and plot statistics of a data set instead")
    p.add_argument("--plot", type=Path, default=None, help="with --stats: PNG path (default: <data set>/stats.png)")
    return p


def _check_out(parser: argparse.ArgumentParser, out: Path) -> None:
    """Create ``out``; one-line errors if it is non-empty, a file, or not writable."""
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        parser.error(f"--out {out}: folder exists and is not empty")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        parser.error(f"--out {out}: cannot write there ({e.strerror or e})")


def _preview(out: Path, rec) -> None:
    """PNG of one scene with its 2D boxes, perspective points and 3D edges (ignored objects in grey)."""
    import cv2
    import numpy as np

    from ...visualization import draw_detections

    if rec.objects:
        boxes = np.stack([o.box2d for o in rec.objects])
        points = np.stack([o.points for o in rec.objects])
        labels = [o.category + (" (ignored)" if o.ignore else "") for o in rec.objects]
        from ...categories import class_id
        from ...categories import class_color

        colors = [(128, 128, 128) if o.ignore else _rgb(class_color(class_id(o.category))) for o in rec.objects]
        image = draw_detections(rec.image, boxes, points, labels, colors)
    else:
        image = rec.image
    (out / PREVIEW_DIR).mkdir(exist_ok=True)
    path = out / PREVIEW_DIR / f"{rec.image_id:06d}.png"
    if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f"{path}: OpenCV could not write the preview")


def _rgb(color: tuple[float, ...]) -> tuple[int, int, int]:
    """A marker colour (RGBA floats in [0, 1]) as an RGB triple 0–255."""
    return tuple(int(round(255.0 * float(c))) for c in color[:3])


def _records(args, config: SynthConfig, out: Path):
    """Generated records in seed order, with a progress bar; previews written on the way."""
    from tqdm import tqdm

    from .scene import generate

    with tqdm(total=args.num, unit="scene", desc="synthrooms", file=sys.stderr) as bar:
        for i, rec in enumerate(generate(args.num, args.seed, config, workers=args.workers)):
            if i < args.preview:
                _preview(out, rec)
            bar.update(1)
            yield rec


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_cli_logging()
    if args.stats is not None:
        if args.out is not None or args.num is not None:
            parser.error("--stats reads a data set; it does not take --out or --num")
        from .stats import print_and_plot

        try:
            print_and_plot(args.stats, args.plot)
        except (OSError, ValueError) as e:
            parser.error(f"--stats {args.stats}: {e}")
        return 0
    if args.out is None or args.num is None:
        parser.error("--out and --num are required (or use --stats DIR_OR_JSON)")
    if args.preview > args.num:
        parser.error(f"--preview {args.preview} exceeds --num {args.num}")
    _check_out(parser, args.out)
    config = SynthConfig(size=args.size)
    out: Path = args.out
    from ..bag import write_bag
    from ..omni3d_json import read_dataset, write_dataset

    records = _records(args, config, out)
    try:
        if args.format in ("json", "both"):
            json_path = write_dataset(out, records, name=JSON_NAME)
            print(f"wrote {json_path}")
            if args.format == "both":  # the bag re-reads the written images: scenes are not held in memory
                write_bag(out / BAG_DIR, read_dataset(json_path), root=out)
                print(f"wrote {out / BAG_DIR}")
        else:
            write_bag(out / BAG_DIR, records)
            print(f"wrote {out / BAG_DIR}")
    except OSError as e:  # disk full, folder removed while writing, ...
        parser.exit(1, f"{parser.prog}: error: writing to {out} failed: {e}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

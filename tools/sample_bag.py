"""The shipped sample bag ``data/sample_bag/``: SynthRooms test-split scenes as a JPEG rosbag2.

    .venv/bin/python tools/sample_bag.py [--out data/sample_bag] [--frames 20]   # = make sample-bag

A checkout tool: it writes the repository's data/sample_bag/.

Frames are the scenes of seeds ``SEED … SEED + frames − 1`` (the first scenes of the test
split, ``recipe.SPLITS``: never trained on) at 640×480, written by :func:`perspectivenet_core.data.bag.write_bag`
with ``image_format="jpeg"`` (``/camera/image_raw/compressed``), CameraInfo, Imu (the
scene's exact gravity) and ``/ground_truth/markers`` at 5 Hz. A bag cannot carry the
``ignore`` flag, so the ground truth written is the scenes' non-ignored objects (objects
under 10 % visible are left out, as the JSON evaluation ignores them). The output depends only on
the seeds, the size and the package versions: rerunning rewrites the same bag. The bag
folder is replaced (generated beside it, then renamed).
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

#: First seed: the test split's first scene (tools/recipe.py SPLITS).
SEED = 2_000_000
FRAMES = 20
SIZE = (640, 480)
DEFAULT_OUT = Path(__file__).resolve().parents[1] / "data" / "sample_bag"
#: Largest bag the repository ships.
MAX_MB = 10.0


def bag_size_mb(path: Path) -> float:
    """Total size of the files of a bag folder, MiB."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file()) / 2**20


def _without_ignored(rec):
    """The record with only its non-ignored objects (a bag has no ignore flag)."""
    import dataclasses

    return dataclasses.replace(rec, objects=[o for o in rec.objects if not o.ignore])


def write_sample_bag(out: Path = DEFAULT_OUT, *, frames: int = FRAMES, seed: int = SEED,
                     size: tuple[int, int] = SIZE, workers: int = 1) -> Path:
    """Generate the scenes and write the JPEG bag at ``out`` (replacing it); returns ``out``.

    Raises:
        ValueError: ``frames`` < 1, or the bag would exceed :data:`MAX_MB`.
    """
    from perspectivenet_core.data.bag import write_bag
    from perspectivenet_core.data.synth import SynthConfig, generate

    if frames < 1:
        raise ValueError(f"frames must be >= 1; got {frames}")
    out = Path(out)
    tmp_dir = out.with_name(f".{out.name}.tmp")  # the bag gets its final name (rosbags names the .mcap after it)
    shutil.rmtree(tmp_dir, ignore_errors=True)
    tmp_dir.mkdir(parents=True)
    try:
        records = (_without_ignored(rec) for rec in generate(frames, seed, SynthConfig(size=size), workers=workers))
        bag = write_bag(tmp_dir / out.name, records, image_format="jpeg")
        size_mb = bag_size_mb(bag)
        if size_mb > MAX_MB:
            raise ValueError(f"{out}: {size_mb:.1f} MB exceeds the sample bag limit of {MAX_MB} MB")
        shutil.rmtree(out, ignore_errors=True)
        bag.rename(out)
    finally:
        shutil.rmtree(tmp_dir, ignore_errors=True)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="tools/sample_bag.py",
                                description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="bag folder (replaced)")
    p.add_argument("--frames", type=int, default=FRAMES)
    p.add_argument("--seed", type=int, default=SEED)
    p.add_argument("--workers", type=int, default=1)
    args = p.parse_args(argv)
    try:
        out = write_sample_bag(args.out, frames=args.frames, seed=args.seed, workers=args.workers)
    except ValueError as error:
        print(f"sample_bag: error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {out}: {args.frames} frames (seeds {args.seed}..{args.seed + args.frames - 1}, "
          f"{SIZE[0]}x{SIZE[1]}, JPEG), {bag_size_mb(out):.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

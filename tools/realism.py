"""``make realism``: how many SynthRooms objects, and real-photo objects, an ImageNet classifier recognises.

    .venv/bin/python tools/realism.py [--scenes 60] [--seed 2000000] [--size 640x480]
        [--classifiers efficientnet_lite0 efficientnet_lite2] [--photos DIR] [--out docs/results]

The measure of ``perspectivenet_core.evaluation.realism`` (issue 25): each object is cropped by its
2D box and classified; recognised = its kind's ImageNet class in the top 5. Objects: the scenes
of seeds ``seed … seed + scenes − 1`` (default: the first 60 scenes of the test split,
``tools/recipe.py`` SPLITS, at 640×480; visibility ≥ 0.5, box sides ≥ 24 px), and the reference
boxes of the real photos in ``--photos`` (default ``data/sunrgbd_samples``; skipped with
a warning when absent). Two classifiers by default: Lite0 (the detector's trunk) and Lite2 (not
the trunk), so renders are not tuned to one network. Writes ``OUT/realism.json`` (every count,
each object's top-5) and ``OUT/realism.md`` (the table), and prints the table.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PHOTOS = REPO / "data" / "sunrgbd_samples"
DEFAULT_OUT = REPO / "docs" / "results"
#: The first scene of the test split (tools/recipe.py SPLITS), its camera size.
SEED, SCENES, SIZE = 2_000_000, 60, (640, 480)
DEFAULT_CLASSIFIERS = ("efficientnet_lite0", "efficientnet_lite2")

log = logging.getLogger("realism")


def measure(*, scenes: int = SCENES, seed: int = SEED, size: tuple[int, int] = SIZE,
            classifiers: tuple[str, ...] = DEFAULT_CLASSIFIERS, photos: Path | None = PHOTOS,
            workers: int = 1) -> dict:
    """The measure on the scenes and the photos with each classifier: the report (see realism.json)."""
    from perspectivenet_core.data.synth import SynthConfig, generate
    from perspectivenet_core.evaluation import realism

    start = time.perf_counter()
    sets = {"synthrooms": realism.synth_objects(generate(scenes, seed, SynthConfig(size=size), workers=workers))}
    if photos is not None and photos.is_dir():
        sets["photos"] = realism.photo_objects(photos)
    elif photos is not None:
        log.warning("no real photos at %s: only SynthRooms is measured", photos)
    report: dict = {"measure": {"top_k": realism.TOP_K, "min_visibility": realism.MIN_VISIBILITY,
                                "min_side_px": realism.MIN_SIDE_PX,
                                "imagenet_classes": {c: [list(p) for p in v] for c, v in
                                                     realism.IMAGENET_CLASSES.items()}},
                    "synthrooms": {"seeds": [seed, seed + scenes - 1], "size": list(size)},
                    "photos": str(photos) if "photos" in sets else None, "classifiers": {}}
    for name in classifiers:
        clf = realism.load_classifier(name)
        entry: dict = {"size": clf.size}
        for key, objs in sets.items():
            top = realism.top_classes(objs.crops, clf)
            hits = realism.recognised(objs.crops, objs.classes, clf, top=top)
            entry[key] = realism.per_class(objs.classes, hits) | {"objects_list": [
                {"origin": o, "class": c, "recognised": bool(h), "top5": t.tolist()}
                for o, c, h, t in zip(objs.origins, objs.classes, hits, top)]}
        report["classifiers"][name] = entry
    report["wall_s"] = round(time.perf_counter() - start, 1)
    return report


def _cell(counts) -> str:
    if counts is None:
        return "—"
    hit, n = counts
    return f"{hit}/{n} ({100 * hit / n:.0f} %)"


def before_counts(path: Path, label: str) -> dict:
    """The SynthRooms counts of an earlier ``realism.json`` (e.g. of the renderer before a change), per classifier."""
    try:
        old = json.loads(Path(path).read_text())
        classifiers = {name: {"synthrooms": {k: c["synthrooms"][k] for k in ("recognised", "objects", "per_class")}}
                       for name, c in old["classifiers"].items() if "synthrooms" in c}
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path}: not a realism.json with SynthRooms counts ({error})") from error
    return {"label": label, "synthrooms": old.get("synthrooms"), "classifiers": classifiers}


def markdown(report: dict) -> str:
    """The table: one row per class and an overall row, a column per object set and classifier.

    With ``report["before"]`` (:func:`before_counts`), each SynthRooms column is preceded by the
    same classifier's column of the earlier renders.
    """
    before = report.get("before")
    sets = {"synthrooms": report["classifiers"], "photos": report["classifiers"]}
    columns = []  # (label prefix, key, classifier, counts source)
    for key in ("synthrooms", "photos"):
        for name in report["classifiers"]:
            if key not in report["classifiers"][name]:
                continue
            if key == "synthrooms" and before and name in before["classifiers"]:
                columns.append((f"SynthRooms {before['label']}", key, name, before["classifiers"]))
            columns.append(("SynthRooms" if key == "synthrooms" else "real photos", key, name, sets[key]))
    short = {name: name.replace("efficientnet_lite", "Lite") + f" {report['classifiers'][name]['size']}²"
             for name in report["classifiers"]}
    classes = []
    for _, key, name, src in columns:
        classes += [c for c in src[name][key]["per_class"] if c not in classes]
    lines = ["| class | " + " | ".join(f"{lab}, {short[n]}" for lab, _, n, _ in columns) + " |",
             "|---|" + "---|" * len(columns)]
    for c in classes:
        cells = [_cell(src[n][k]["per_class"].get(c)) for _, k, n, src in columns]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines.append("| **all** | " + " | ".join(
        "**" + _cell([src[n][k]["recognised"], src[n][k]["objects"]]) + "**" for _, k, n, src in columns) + " |")
    s0, s1 = report["synthrooms"]["seeds"]
    head = (f"Objects recognised (an ImageNet class of their kind in the top {report['measure']['top_k']}): "
            f"SynthRooms seeds {s0}..{s1} at {'x'.join(map(str, report['synthrooms']['size']))} (visibility ≥ "
            f"{report['measure']['min_visibility']}, box sides ≥ {report['measure']['min_side_px']:g} px)"
            + (", and the reference boxes of the real photos" if report["photos"] else "") + ".")
    return head + "\n\n" + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from perspectivenet_core.evaluation.realism import CLASSIFIERS

    p = argparse.ArgumentParser(prog="tools/realism.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", type=int, default=SCENES, help="SynthRooms scenes")
    p.add_argument("--seed", type=int, default=SEED, help="first scene's seed (default: the test split's first)")
    p.add_argument("--size", default="x".join(map(str, SIZE)), help="scene size WxH")
    p.add_argument("--classifiers", nargs="+", choices=CLASSIFIERS, default=list(DEFAULT_CLASSIFIERS))
    p.add_argument("--photos", type=Path, default=PHOTOS, help="folder of real photos N/img.jpg + N/detections.json")
    p.add_argument("--no-photos", action="store_true", help="measure SynthRooms only")
    p.add_argument("--workers", type=int, default=1, help="processes generating the scenes")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, help="folder of realism.json and realism.md")
    p.add_argument("--before", type=Path, help="an earlier realism.json (same seeds): its SynthRooms counts beside")
    p.add_argument("--before-label", default="before", help="the earlier renders' name in the table")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        p.error(f"--size must be WxH; got {args.size!r}")
    if args.scenes < 1:
        p.error(f"--scenes must be >= 1; got {args.scenes}")
    report = measure(scenes=args.scenes, seed=args.seed, size=(w, h), classifiers=tuple(args.classifiers),
                     photos=None if args.no_photos else args.photos, workers=args.workers)
    if args.before is not None:
        report["before"] = before_counts(args.before, args.before_label)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "realism.json").write_text(json.dumps(report, indent=1) + "\n")
    table = markdown(report)
    (args.out / "realism.md").write_text(table)
    print(table)
    log.info("wrote %s and %s (%.0f s)", args.out / "realism.json", args.out / "realism.md", report["wall_s"])
    return 0


if __name__ == "__main__":
    sys.exit(main())

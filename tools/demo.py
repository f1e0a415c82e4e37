"""``make demo`` and ``make demo-real``: the shipped model on the sample bag, and on real photos.

    tools/demo.py [--out demo_output] [--frames N] [--through node|direct]
    tools/demo.py --real [--out demo_output/real] [--pitch-deg 15]
    tools/demo.py --through direct --record-results      # = make results

Sample bag (``data/sample_bag``, SynthRooms test scenes with ground truth): the bag is
replayed through the detector node over DDS (perspectivenet-replay's ``--through node
--fast --eval``, the Imu as gravity source), and OUT receives

- ``bag/``: the output bag (inputs + ``/perspectivenet/markers`` + ``/perspectivenet/overlay``),
- ``bag_eval/``: the evaluation report (report.json, report.md, plots),
- ``overlays/``: a few overlay frames as PNG,
- ``summary.json``: frames, detections, mAP@0.15, perspective-point error, latency (also printed).

``--frames N`` replays only the first N frames (copied raw into ``OUT/input_bag``).
``--record-results`` also writes the figures to ``docs/results/sample_bag.json`` (the
regression test's reference), one overlay to ``docs/overlay.png``, and re-renders the generated
tables of ``docs/results.md`` and ``README.md`` (``tools/results_tables.py``).

Real images (``--real``): the five SUN RGB-D photos of ``data/sunrgbd_samples/N/``
(``img.jpg``, ``cam_K.txt``) are written into a JPEG bag with their K and replayed
through the node with its default gravity source, the model's learned camera (``--pitch-deg``
fixes the pitch instead, roll 0; a model without a camera head gets a typical 15°). Output:
``OUT/bag`` and ``OUT/overlays/``. There is no 3D ground truth; the photos' reference 2D boxes
(``detections.json``) give one figure (:func:`reference_matches`): how many of the reference
boxes of our classes a detection of the same class finds at 2D IoU ≥ 0.5 (the Predictor the
node calls, at the node's default score threshold).
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from perspectivenet_core.data.bag import BagError, iter_messages
from perspectivenet_core.data.markers import count_detections
from perspectivenet_core.evaluation import main_errors
from perspectivenet_core.predictor import default_checkpoint_path

from perspectivenet_ros import replay as replay_tool
from perspectivenet_ros.model import has_camera_head
from perspectivenet_ros.recorder import EVAL_SUFFIX, BagRecorder, evaluate_bag
from perspectivenet_ros.runners import OVERLAY_TOPIC

import results_tables  # tools/results_tables.py, beside this file

REPO = Path(__file__).resolve().parents[1]
SAMPLE_BAG = REPO / "data" / "sample_bag"
REAL_DIR = REPO / "data" / "sunrgbd_samples"
RESULTS_JSON = REPO / "docs" / "results" / "sample_bag.json"
README_OVERLAY = REPO / "docs" / "overlay.png"
#: Largest README figure (bytes).
MAX_FIGURE_BYTES = 300 * 1024
#: Typical downward pitch of a hand-held / tripod indoor camera, used when none is known.
TYPICAL_PITCH_DEG = 15.0
#: More overlays than any sample bag has frames: all of them.
FRAMES_ALL = 10_000
OUTPUTS = ("input_bag", "bag", "bag" + EVAL_SUFFIX, "overlays", "summary.json")


def truncate_bag(src: Path, dst: Path, frames: int) -> int:
    """Copy the messages of the first ``frames`` images of ``src`` (raw CDR) into a new bag ``dst``.

    A frame's messages share its stamp (write_bag's layout): everything logged before the
    (frames+1)-th image's time is kept. Returns the number of images copied.
    """
    info = replay_tool.inspect_bag(src)
    image_times = [t for topic, _, t, _ in iter_messages(src, [info.image], deserialize=False)]
    if frames >= len(image_times):
        frames = len(image_times)
    cutoff = image_times[frames] if frames < len(image_times) else None
    with BagRecorder(dst) as out:
        for topic, msgtype, t, raw in iter_messages(src, deserialize=False):
            if cutoff is not None and t >= cutoff:
                break
            out.write_raw(topic, msgtype, t, raw)
    return frames


def extract_overlays(bag: Path, out_dir: Path, count: int) -> list[Path]:
    """Write ``count`` overlay frames of ``bag``, evenly spread over it, as PNGs; returns their paths."""
    import cv2

    from perspectivenet_core.data.bag import image_from_msg

    stamps = [t for _, _, t, _ in iter_messages(bag, [OVERLAY_TOPIC], deserialize=False)]
    if not stamps or count <= 0:
        return []
    picks = {int(i) for i in np.unique(np.linspace(0, len(stamps) - 1, min(count, len(stamps))).round())}
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    overlays = (msg for _, _, _, msg in iter_messages(bag, [OVERLAY_TOPIC]))
    for i, msg in enumerate(overlays):
        if i in picks:
            path = out_dir / f"overlay_{i:03d}.png"
            if not cv2.imwrite(str(path), cv2.cvtColor(image_from_msg(msg), cv2.COLOR_RGB2BGR)):
                raise OSError(f"{path}: OpenCV could not write the overlay")
            paths.append(path)
    return paths


def _replay(bag: Path, out_bag: Path, *, through: str, model: str | None, score_threshold: float,
            gravity: str = "auto", pitch_deg: float = 0.0, threads: int | None = None) -> dict:
    """perspectivenet-replay BAG --out OUT_BAG --through T --fast, as a function call."""
    options = replay_tool.ReplayOptions(through=through, fast=True, gravity=gravity, pitch_deg=pitch_deg,
                                        score_threshold=score_threshold, model=model)
    return replay_tool.replay(bag, out_bag, options)


def _clean(out: Path) -> None:
    for name in OUTPUTS:
        path = out / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()


def summarize(replayed: dict, report: dict | None) -> dict:
    """The demo's figures from the replay summary and the evaluation report."""
    out = {"frames": replayed.get("frames"), "frames_answered": replayed.get("frames_answered"),
           "detections": replayed.get("detections"), "through": replayed.get("through"),
           "replay_fps": replayed.get("fps"), "node_inference_ms": replayed.get("node_inference_ms"),
           "node_processing_ms": replayed.get("node_processing_ms")}
    if report is not None:
        match = main_errors(report)
        out.update({"metric": report["main"]["metric"], "mAP": report["main"]["mAP"],
                    "mAP_all": report["main"]["mAP_all"],
                    "per_class_AP": report[report["main"]["metric"]]["per_class"],
                    "pp_error_px_mean": match["pp_px"]["mean"], "pp_error_px_median": match["pp_px"]["median"],
                    "matched_pairs": match["n_pairs"]})
    return out


def run_sample(out: Path, *, bag: Path = SAMPLE_BAG, frames: int | None = None, through: str = "node",
               model: str | None = None, score_threshold: float = 0.5, overlays: int = 4) -> dict:
    """The sample-bag demo into ``out``; returns the summary (also written to ``out/summary.json``)."""
    out.mkdir(parents=True, exist_ok=True)
    _clean(out)
    if frames is not None:
        truncate_bag(bag, out / "input_bag", frames)
        bag = out / "input_bag"
    print(f"[demo] replaying {bag} through the {through} with {model or 'the shipped default model'}", flush=True)
    replayed = _replay(bag, out / "bag", through=through, model=model, score_threshold=score_threshold)
    print(f"[demo] evaluating {out / 'bag'} against /ground_truth/markers", flush=True)
    report, files = evaluate_bag(out / "bag", replay_tool.MARKERS_TOPIC, detections_topic=replay_tool.DETECTIONS_TOPIC)
    summary = summarize(replayed, report)
    summary.update({"input": str(bag), "model": model or "default",
                    "model_path": str(model or default_checkpoint_path()),
                    "score_threshold": score_threshold,
                    "gravity": "imu", "report": str(files.get("report.json", out / "bag_eval")),
                    "overlays": [str(p) for p in extract_overlays(out / "bag", out / "overlays", overlays)]})
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


def _load_real(folder: Path):
    """The ImageRecords (no objects) of ``folder/N/img.jpg`` with ``cam_K.txt``, N in sorted order."""
    import cv2

    from perspectivenet_core.data.records import ImageRecord

    records = []
    dirs = sorted((d for d in folder.iterdir() if (d / "img.jpg").is_file()), key=lambda d: d.name)
    if not dirs:
        raise FileNotFoundError(f"{folder}: no N/img.jpg images")
    for i, d in enumerate(dirs):
        bgr = cv2.imread(str(d / "img.jpg"), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"{d / 'img.jpg'}: unreadable image")
        K = np.loadtxt(d / "cam_K.txt").reshape(3, 3)
        h, w = bgr.shape[:2]
        records.append(ImageRecord(image_id=i, width=w, height=h, K=K, pitch=0.0, roll=0.0,
                                   image=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
    return records


def run_real(out: Path, *, folder: Path = REAL_DIR, through: str = "node", model: str | None = None,
             score_threshold: float = 0.5, pitch_deg: float | None = None) -> dict:
    """The real-image demo into ``out``: bag of the photos, replay (learned camera unless ``pitch_deg``), overlays."""
    from perspectivenet_core.data.bag import write_bag
    from perspectivenet_core.predictor import Predictor

    out.mkdir(parents=True, exist_ok=True)
    _clean(out)
    records = _load_real(folder)
    predictor = Predictor.from_checkpoint(model)
    if pitch_deg is None and not has_camera_head(predictor):
        pitch_deg = TYPICAL_PITCH_DEG
    gravity = "model" if pitch_deg is None else "fixed"
    said = "the model's learned camera" if pitch_deg is None else f"fixed pitch {pitch_deg:g} deg, roll 0"
    write_bag(out / "input_bag", records, image_format="jpeg", with_imu=False, with_ground_truth=False, rate_hz=1.0)
    print(f"[demo] {len(records)} real images from {folder}; gravity: {said} (their true pitch/roll are unknown)",
          flush=True)
    replayed = _replay(out / "input_bag", out / "bag", through=through, model=model, score_threshold=score_threshold,
                       gravity=gravity, pitch_deg=pitch_deg or 0.0)
    summary = summarize(replayed, None)
    predictor.score_threshold = score_threshold
    summary.update({"input": str(folder), "gravity": said, "score_threshold": score_threshold,
                    "reference": reference_matches(folder, predictor, pitch_deg),
                    "overlays": [str(p) for p in extract_overlays(out / "bag", out / "overlays", len(records))]})
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    return summary


#: IoU at which a detection finds a reference 2D box of the real photos.
REFERENCE_IOU = 0.5


def reference_matches(folder: Path, predictor, pitch_deg: float | None = None) -> dict:
    """Reference 2D boxes of our classes (``N/detections.json``) found by a same-class detection.

    Detections by decreasing score take the unmatched same-class reference box of highest 2D
    IoU ≥ :data:`REFERENCE_IOU` (the evaluation's matching, matching.match_same_class); names
    outside our classes (e.g. NYU's "refridgerator") are not counted. ``pitch_deg`` None: the
    model's camera.

    Returns:
        {"reference_boxes", "found", "detections", "per_photo": [{"photo", "reference_boxes", "found",
        "detections"}]}.
    """
    import cv2
    import torch
    from torchvision.ops import box_iou

    from perspectivenet_core.evaluation.matching import match_same_class

    per_photo = []
    pitch = None if pitch_deg is None else float(np.radians(pitch_deg))
    for d in sorted(p for p in folder.iterdir() if (p / "img.jpg").is_file() and (p / "detections.json").is_file()):
        refs = [r for r in json.loads((d / "detections.json").read_text()) if r["class"] in predictor.class_names]
        bgr = cv2.imread(str(d / "img.jpg"))
        dets = predictor.predict(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), np.loadtxt(d / "cam_K.txt").reshape(3, 3),
                                 pitch=pitch, roll=None if pitch is None else 0.0)
        found = 0
        if refs and len(dets):
            iou = box_iou(torch.as_tensor(dets.boxes2d, dtype=torch.float64),
                          torch.tensor([r["bbox"] for r in refs], dtype=torch.float64)).numpy()
            matched = match_same_class(iou, dets.scores, np.array(dets.class_names),
                                       np.array([r["class"] for r in refs]), REFERENCE_IOU)
            found = int((matched >= 0).sum())
        per_photo.append({"photo": d.name, "reference_boxes": len(refs), "found": found, "detections": len(dets)})
    return {"reference_boxes": sum(p["reference_boxes"] for p in per_photo),
            "found": sum(p["found"] for p in per_photo),
            "detections": sum(p["detections"] for p in per_photo), "iou": REFERENCE_IOU, "per_photo": per_photo}


def model_sha256(path: str | Path) -> str:
    """SHA-256 of a checkpoint file: which model a recorded result belongs to."""
    import hashlib

    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _busiest_overlay(summary: dict) -> str:
    """Of the overlays written, the one of the frame with the most detections (the first on ties)."""
    bag = Path(summary["overlays"][0]).parents[1] / "bag"
    counts = [count_detections(msg) for _, _, _, msg in iter_messages(bag, [replay_tool.MARKERS_TOPIC], required=True)]
    by_frame = {int(Path(p).stem.split("_")[-1]): p for p in summary["overlays"]}
    return by_frame[max(by_frame, key=lambda i: (counts[i] if i < len(counts) else 0, -i))]


def record_results(summary: dict, results_json: Path = RESULTS_JSON, figure: Path = README_OVERLAY) -> None:
    """Write the reference figures (``docs/results/sample_bag.json``) and the README overlay."""
    import cv2

    keep = ("frames", "detections", "metric", "mAP", "mAP_all", "per_class_AP", "pp_error_px_mean",
            "pp_error_px_median", "matched_pairs", "score_threshold", "model")
    results_json.parent.mkdir(parents=True, exist_ok=True)
    record = {k: summary.get(k) for k in keep}
    record["model_sha256"] = model_sha256(summary.get("model_path") or default_checkpoint_path())
    results_json.write_text(json.dumps(record, indent=1) + "\n")
    if summary["overlays"]:
        image = cv2.imread(_busiest_overlay(summary))
        for scale in (1.0, 0.75, 0.5):  # the README figure stays small
            small = image if scale == 1.0 else cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
            ok, png = cv2.imencode(".png", small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
            if ok and len(png) <= MAX_FIGURE_BYTES:
                figure.write_bytes(png.tobytes())
                break
    print(f"[demo] recorded {results_json} and {figure}", flush=True)


def _fmt(value, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else format(value * scale, spec)


def print_summary(summary: dict, out: Path) -> None:
    lines = [f"frames {summary['frames']} (answered {summary['frames_answered']}), detections {summary['detections']}"]
    if "mAP" in summary:
        lines.append(f"{summary['metric']} mAP (main classes) {_fmt(summary['mAP'], '.1f', 100)} %, all classes "
                     f"{_fmt(summary['mAP_all'], '.1f', 100)} %; perspective-point error "
                     f"{_fmt(summary['pp_error_px_mean'], '.1f')} px mean over {summary['matched_pairs']} matches")
    if "reference" in summary:
        ref = summary["reference"]
        lines.append(f"reference boxes found: {ref['found']} of {ref['reference_boxes']} (same class, 2D IoU >= "
                     f"{ref['iou']:g}; {ref['detections']} detections)")
    lines.append(f"latency: Predictor {_fmt(summary['node_inference_ms'], '.0f')} ms, image received to markers "
                 f"published {_fmt(summary['node_processing_ms'], '.0f')} ms (node medians); replay "
                 f"{_fmt(summary['replay_fps'], '.2f')} frames/s")
    lines.append(f"output: {out}/ (bag/, overlays/, summary.json" + (", bag_eval/)" if "mAP" in summary else ")"))
    print("\n".join("[demo] " + line for line in lines), flush=True)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tools/demo.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default demo_output, --real: demo_output/real)")
    p.add_argument("--bag", type=Path, default=SAMPLE_BAG, help="input bag with ground truth")
    p.add_argument("--frames", type=int, default=None, help="replay only the first N frames")
    p.add_argument("--through", choices=("node", "direct"), default="node")
    p.add_argument("--model", default=None, help="checkpoint (default: the shipped model)")
    p.add_argument("--score-threshold", type=float, default=0.5)
    p.add_argument("--overlays", type=int, default=4, help="overlay PNGs to write")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--real", action="store_true", help="the SUN RGB-D photos instead of the sample bag")
    p.add_argument("--real-dir", type=Path, default=REAL_DIR)
    p.add_argument("--pitch-deg", type=float, default=None,
                   help="--real: fix the camera pitch (default: the model's learned camera)")
    p.add_argument("--record-results", action="store_true",
                   help="write docs/results/sample_bag.json, docs/overlay.png and the generated tables (make results)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import torch

    torch.set_num_threads(max(1, args.threads))
    try:
        if args.real:
            out = args.out or REPO / "demo_output" / "real"
            summary = run_real(out, folder=args.real_dir, through=args.through, model=args.model,
                               score_threshold=args.score_threshold, pitch_deg=args.pitch_deg)
        else:
            if args.record_results and (args.frames is not None or args.bag != SAMPLE_BAG):
                raise ValueError("--record-results records the whole shipped sample bag; drop --frames/--bag")
            out = args.out or REPO / "demo_output"
            overlays = FRAMES_ALL if args.record_results else args.overlays  # the README figure: the busiest frame
            summary = run_sample(out, bag=args.bag, frames=args.frames, through=args.through, model=args.model,
                                 score_threshold=args.score_threshold, overlays=overlays)
            if args.record_results:
                record_results(summary)
                for path in results_tables.write_tables():  # the generated tables quote sample_bag.json
                    print(f"[demo] rewrote the generated tables in {path}", flush=True)
    except (BagError, FileNotFoundError, ValueError) as error:  # ParameterError is a ValueError
        print(f"demo: error: {error}", file=sys.stderr)
        return 2
    print_summary(summary, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``perspectivenet-replay IN [--out OUT] [--through node|direct] [--rate R | --fast] [--eval] [--model PATH]``.

Plays a rosbag2 bag (MCAP or sqlite3, read by rosbags) or a bare ``.mcap`` file through
the detector and records a new MCAP bag: every input message, plus the detector's
``/perspectivenet/markers`` and ``/perspectivenet/overlay``.

- ``--through node`` (default): the real :class:`DetectorNode` runs in this process (its
  own context and executor thread) with reliable input QoS; its inputs are remapped to
  the bag's topics and the bag's raw CDR is published to it over DDS. Each image waits
  for its markers (and overlay) before the next is sent, so no frame is dropped, and
  frames are paced at the bag's timing (``--fast``: as fast as the node answers).
  ``--rate R`` forces R × the bag's timing without waiting: what the node drops is counted.
- ``--through direct``: the same frame preparation and Predictor, called without DDS.

Output messages are logged at their image's bag time. ``--eval`` then matches the markers
with ``/ground_truth/markers`` by stamp (recorder.evaluate_bag) and writes the report and
plots into ``OUT_eval/``. A missing, truncated or unreadable input exits 2 naming the file;
Ctrl-C or SIGTERM stops the replay, and the output bag is still closed and readable.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from perspectivenet_core.data.bag import (TYPE_COMPRESSED, TYPE_IMAGE, TYPE_IMU, TYPE_INFO, BagError, iter_messages,
                                          offered_qos)

from .params import DetectorParams, ParameterError, check
from .detector_node import OUTPUT_DEPTH
from .recorder import BagRecorder, evaluate_bag, output_qos
from .runners import (DETECTIONS_2D_TOPIC, DETECTIONS_TOPIC, LABEL_INFO_TOPIC, MARKERS_TOPIC, OVERLAY_TOPIC,
                      DirectRunner, NodeRunner)

EXIT_ERROR, EXIT_INTERRUPTED = 2, 130


@dataclass
class BagTopics:
    """The input topics found in a bag (first of each type)."""

    image: str
    compressed: bool
    camera_info: str
    imu: str | None
    images: int | None  # number of image messages, when the bag says


def inspect_bag(path: Path) -> BagTopics:
    """Find the image, CameraInfo and Imu topics; BagError naming the file if unusable."""
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise BagError(f"{path}: no such bag (directory with metadata.yaml, or .mcap file)")
    try:
        with AnyReader([path]) as reader:
            found = [(c.topic, c.msgtype, c.msgcount) for c in reader.connections]
    except Exception as error:  # rosbags raises many kinds for a damaged file; all mean "unreadable"
        raise BagError(f"{path}: unreadable or truncated bag ({type(error).__name__}: {error})") from None

    def first(*types: str):
        return next(((t, m, n) for t, m, n in found if m in types), None)

    image, info, imu = first(TYPE_IMAGE, TYPE_COMPRESSED), first(TYPE_INFO), first(TYPE_IMU)
    if image is None or info is None:
        raise BagError(f"{path}: needs a sensor_msgs/Image or CompressedImage topic and a CameraInfo topic; "
                       f"found {[(t, m) for t, m, _ in found]}")
    return BagTopics(image=image[0], compressed=image[1] == TYPE_COMPRESSED, camera_info=info[0],
                     imu=imu[0] if imu else None, images=image[2] or None)


@dataclass(frozen=True, kw_only=True)
class ReplayOptions:
    """How a replay runs: the options of ``perspectivenet-replay`` (its CLI builds one of these)."""

    through: str = "node"  # "node": the ROS node over DDS; "direct": the Predictor without DDS
    rate: float | None = None  # force R x the bag's timing without waiting for the node (None: lockstep)
    fast: bool = False  # no pacing: as fast as the node answers
    model: str | None = None  # checkpoint; None: the shipped model
    device: str = "cpu"
    score_threshold: float = 0.5
    max_detections: int = 100
    gravity: str = "auto"  # auto | model | imu | fixed ("auto": the bag's Imu if it has one, else the camera head)
    pitch_deg: float = 0.0  # gravity "fixed"
    roll_deg: float = 0.0
    overlay: bool = True  # record /perspectivenet/overlay
    frame_timeout_s: float = 30.0  # node mode: wait at most this long for one frame's output

    def __post_init__(self) -> None:
        if self.through not in ("node", "direct"):
            raise ValueError(f"ReplayOptions.through must be 'node' or 'direct'; got {self.through!r}")
        if self.rate is not None and not self.rate > 0:
            raise ValueError(f"--rate must be > 0; got {self.rate}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ReplayOptions:
        """The options of parsed ``perspectivenet-replay`` arguments (:func:`build_parser`)."""
        return cls(through=args.through, rate=args.rate, fast=args.fast, model=args.model, device=args.device,
                   score_threshold=args.score_threshold, max_detections=args.max_detections,
                   gravity=args.gravity, pitch_deg=args.pitch_deg, roll_deg=args.roll_deg,
                   overlay=not args.no_overlay, frame_timeout_s=args.frame_timeout)


def detector_params(options: ReplayOptions, topics: BagTopics) -> DetectorParams:
    """The detector's parameters for this replay (ParameterError naming a bad option)."""
    gravity = options.gravity if options.gravity != "auto" else ("imu" if topics.imu else "model")
    params = DetectorParams(model_path=options.model or "", device=options.device,
                            score_threshold=options.score_threshold, max_detections=options.max_detections,
                            gravity_source=gravity, pitch_deg=options.pitch_deg, roll_deg=options.roll_deg,
                            overlay="on" if options.overlay else "off", input_reliability="reliable",
                            compressed=topics.compressed, warn_throttle_s=1.0)
    for name in ("device", "score_threshold", "max_detections", "gravity_source", "pitch_deg", "roll_deg"):
        reason = check(name, getattr(params, name))
        if reason is not None:
            raise ParameterError(reason.replace("parameter", "option", 1))
    return params


class Progress:
    """tqdm bar with frames, detections and throughput (stderr)."""

    def __init__(self, total: int | None, label: str) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=label, unit="frame", file=sys.stderr, dynamic_ncols=True)
        self.frames = self.detections = self.answered = 0
        self.start = time.perf_counter()

    def frame(self, detections: int | None) -> None:
        self.frames += 1
        if detections is not None:
            self.answered += 1
            self.detections += detections
        self.bar.update(1)
        self.bar.set_postfix(detections=self.detections, fps=f"{self.fps:.1f}", refresh=False)

    @property
    def fps(self) -> float:
        elapsed = time.perf_counter() - self.start
        return self.answered / elapsed if elapsed > 0 else 0.0

    def close(self) -> dict:
        self.bar.close()
        return {"frames": self.frames, "frames_answered": self.answered, "detections": self.detections,
                "seconds": round(time.perf_counter() - self.start, 3), "fps": round(self.fps, 3)}


def replay(path: Path, out: Path, options: ReplayOptions = ReplayOptions(), predictor=None) -> dict:
    """Replay bag ``path`` into the new bag ``out``; returns the summary.

    Args:
        path: input bag (rosbag2 folder or .mcap file).
        out: output bag folder (created).
        options: how to run (the CLI's options).
        predictor: an already loaded Predictor (default: loaded from ``options``).

    Raises:
        BagError, ParameterError: bad input or option. KeyboardInterrupt propagates after the bag is closed.
    """
    topics = inspect_bag(path)
    params = detector_params(options, topics)
    from .model import apply_settings, load_predictor

    if predictor is None:
        predictor = load_predictor(params)
    apply_settings(predictor, params)  # a handed-in Predictor too: both runners then answer with the options
    inputs = {topics.image, topics.camera_info} | ({topics.imu} if topics.imu else set())
    summary: dict = {"input": str(path), "output": str(out), "through": options.through}
    with BagRecorder(out) as recorder:
        for topic, profiles in offered_qos(path).items():  # the input topics keep what their bag recorded
            recorder.offer(topic, profiles)
        for topic in (MARKERS_TOPIC, OVERLAY_TOPIC, DETECTIONS_TOPIC, DETECTIONS_2D_TOPIC):  # what the node offers
            recorder.offer(topic, [output_qos(OUTPUT_DEPTH)])
        recorder.offer(LABEL_INFO_TOPIC, [output_qos(1, latched=True)])
        runner_cls = NodeRunner if options.through == "node" else DirectRunner
        progress = Progress(topics.images, f"replay ({options.through})")
        pace = None if options.fast else (options.rate or 1.0)
        stop = threading.Event()

        def pump(runner) -> None:
            """The bag's messages into the output bag and the runner, in time order (paced unless fast)."""
            first_bag = first_wall = None
            for topic, msgtype, time_ns, raw in iter_messages(path, deserialize=False):
                if stop.is_set():
                    return
                recorder.write_raw(topic, msgtype, time_ns, raw)
                if topic not in inputs:
                    continue
                if pace is not None:
                    first_bag = time_ns if first_bag is None else first_bag
                    first_wall = time.perf_counter() if first_wall is None else first_wall
                    delay = first_wall + (time_ns - first_bag) * 1e-9 / pace - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                answered = runner.feed(topic, msgtype, time_ns, raw)
                if topic == topics.image:
                    progress.frame(answered)

        try:
            with runner_cls(predictor, params, topics, recorder, lockstep=options.rate is None,
                            frame_timeout_s=options.frame_timeout_s) as runner:
                if options.through == "node":  # the node infers in this thread, as the executables do
                    _pump_beside(runner, pump, stop)
                else:
                    pump(runner)
                summary.update(runner.finish())
        finally:
            stop.set()
            summary.update(progress.close())
    summary["topics"] = dict(recorder.counts)
    return summary


def _pump_beside(runner, pump, stop: threading.Event) -> None:
    """Run ``pump(runner)`` in a thread while this thread serves the runner's node; re-raise its error.

    Inference stays in the calling thread (torch in another thread ran the shipped model ~1.6×
    slower with 2 threads), the bag is read and fed in the other one. Ctrl-C here stops both.
    """
    failure: list[BaseException] = []

    def run() -> None:
        try:
            pump(runner)
            runner.drain()  # without lockstep the last frames are still being answered
        except BaseException as error:  # handed to the serving thread
            failure.append(error)
        finally:
            runner.stop_serving()

    thread = threading.Thread(target=run, name="perspectivenet-replay-pump", daemon=True)
    thread.start()
    try:
        runner.serve()
    finally:
        stop.set()
        runner.stop_serving()  # after Ctrl-C: the pump's waits end too
        thread.join()
    if failure:
        raise failure[0]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="perspectivenet-replay", description=__doc__.split("\n\n")[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", type=Path, help="rosbag2 directory (MCAP or sqlite3) or a bare .mcap file")
    parser.add_argument("--out", type=Path, help="output bag directory (default: IN_perspectivenet beside IN)")
    parser.add_argument("--through", choices=("node", "direct"), default="node",
                        help="node: the ROS node over DDS (default); direct: the Predictor without DDS")
    timing = parser.add_mutually_exclusive_group()
    timing.add_argument("--rate", type=float, help="force R × the bag's timing, not waiting for the node")
    timing.add_argument("--fast", action="store_true", help="as fast as the node answers (no pacing)")
    parser.add_argument("--eval", action="store_true", help="evaluate against /ground_truth/markers")
    parser.add_argument("--model", help="checkpoint (.safetensors); default: the shipped model")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto (default cpu)")
    parser.add_argument("--score-threshold", type=float, default=0.5)
    parser.add_argument("--max-detections", type=int, default=100)
    parser.add_argument("--gravity", choices=("auto", "model", "imu", "fixed"), default="auto",
                        help="auto: the bag's Imu when it has one, else the learned camera head")
    parser.add_argument("--pitch-deg", type=float, default=0.0, help="--gravity fixed: camera pitch (> 0 looking down)")
    parser.add_argument("--roll-deg", type=float, default=0.0, help="--gravity fixed: camera roll")
    parser.add_argument("--no-overlay", action="store_true", help="do not record /perspectivenet/overlay")
    parser.add_argument("--threads", type=int, help="torch CPU threads (default: torch's own choice)")
    parser.add_argument("--frame-timeout", type=float, default=30.0,
                        help="seconds to wait for one frame's output before moving on (node mode)")
    return parser


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        options = ReplayOptions.from_args(args)
    except ValueError as error:
        print(f"perspectivenet-replay: error: {error}", file=sys.stderr)
        return EXIT_ERROR
    path = args.input
    out = args.out or path.with_name(path.stem + "_perspectivenet")
    if args.threads is not None:
        import torch

        torch.set_num_threads(max(1, args.threads))
    signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        summary = replay(path, out, options)
    except KeyboardInterrupt:
        print(f"perspectivenet-replay: interrupted; {out} holds the frames processed so far", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (BagError, ParameterError) as error:
        print(f"perspectivenet-replay: error: {error}", file=sys.stderr)
        return EXIT_ERROR
    if args.eval:
        try:
            report, files = evaluate_bag(out, MARKERS_TOPIC, detections_topic=DETECTIONS_TOPIC)
        except BagError as error:
            print(f"perspectivenet-replay: error: --eval: {error}", file=sys.stderr)
            return EXIT_ERROR
        summary["eval"] = {"main": report["main"], "files": {k: str(v) for k, v in files.items()}}
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

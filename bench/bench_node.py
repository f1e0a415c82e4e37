"""Benchmark of the ROS glue at 640×480: the node's overhead per frame, and replay throughput.

Prints one JSON object.

- ``node_overhead_ms``: publish of an Image to receipt of its MarkerArray (real DDS, in one
  process, the detector spun by its own executor and inferring in the main thread as the
  ``detector`` executable does, the camera and receiver on another; reliable QoS, lockstep;
  received as raw CDR, so the consumer's own Python deserialisation is not counted), minus the
  Predictor's own time for that frame (measured inside the node around ``predict``): DDS both
  ways, decoding, CameraInfo checks, marker building. Median and p95 over ``--frames`` frames
  after warm-up, split into the part inside the node (image callback → markers published, minus
  the Predictor) and transport; at 0 detections (DELETEALL only) and 20 detections (81 markers).
  Target < 5 ms. On a loaded machine wall times include waiting for a CPU, so the worker
  thread's CPU time outside the Predictor (``worker_cpu_outside_predictor_ms``) is reported too.
- ``markers``: building one frame's 20-detection MarkerArray as rclpy objects and serialising it
  (the old path) against writing its CDR directly (``marker_cdr``), best of 200; and building and
  serialising that frame's Detection3DArray and Detection2DArray (``~/detections``, ``~/detections_2d``).
- ``inference``: the node's own Predictor time per frame against the same Predictor on the same
  frame called directly in this thread (``predictor_alone_ms``), ``--inference-reps`` times each,
  alternated, each rep's node time against that rep's Predictor time, median over reps:
  ``node_main_thread_over_predictor`` with inference in the main thread, as the ``detector``
  executables run it (target: within 10 %), and ``node_own_thread_over_predictor`` in the node's
  worker thread (what in-process users of ``DetectorNode`` get by default).
- ``replay``: frames/s of ``perspectivenet-replay --fast`` through the node (DDS) and
  ``--through direct`` (no DDS) on the same SynthRooms bag with the same Predictor, in the
  same run; their ratio is the cost of going through ROS.

The model is a randomly initialised ModelConfig.tiny() (or ``--model PATH``) with score
threshold 0 and 20 detections per image, so every frame carries a full MarkerArray.

    .venv/bin/python bench/bench_node.py [--frames 40] [--replay-frames 12] [--model PATH]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import struct
import threading
import time
from pathlib import Path

import numpy as np
import torch

from perspectivenet_ros.testing import RELIABLE, Camera, RosGraph, camera_info, header, wait_for
from visualization_msgs.msg import MarkerArray

from perspectivenet_core.data.bag import write_bag
from perspectivenet_core.data.synth import SynthConfig, generate
from perspectivenet_core.predictor import Predictor
from perspectivenet_ros.conversions import rgb_to_image
from perspectivenet_ros.replay import ReplayOptions, replay

WIDTH, HEIGHT = 640, 480
WARMUP = 3
#: CDR of a MarkerArray: 4-byte encapsulation, uint32 marker count, then marker 0's header.stamp.
FIRST_STAMP_OFFSET = 8


def tiny_checkpoint(folder: Path) -> Path:
    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import save_checkpoint
    from perspectivenet_core.model.config import ModelConfig
    from perspectivenet_core.model.perspectivenet import build_model

    torch.manual_seed(0)
    config = ModelConfig.tiny(camera_head=True)
    return save_checkpoint(folder / "tiny.safetensors", build_model(config), config=config,
                           class_names=list(CLASSES), provenance={"purpose": "bench_node: random weights"})


def percentiles(values: list[float]) -> dict[str, float]:
    a = np.asarray(values)
    return {"median": round(float(np.median(a)), 3), "p95": round(float(np.percentile(a, 95)), 3),
            "min": round(float(a.min()), 3), "n": int(a.size)}


class _OwnExecutor:
    """The detector spun by an executor of its own in another thread, as ``detector`` spins it.

    The benchmark's camera and markers subscription stay on the graph's executor (a client elsewhere).
    """

    def __init__(self, node) -> None:
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

        self.node = node
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)

        def spin() -> None:
            try:
                self.executor.spin()
            except ExternalShutdownException:
                pass

        self.thread = threading.Thread(target=spin, name="detector-executor", daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=5)
        self.thread.join(timeout=5)
        self.node.destroy_node()


def node_overhead(predictor, record, frames: int, detections: int, inference_thread: bool = False) -> dict:
    """Lockstep frames through a live node, inference in the main thread as the executables run it.

    ``inference_thread``: in the node's own worker thread instead.

    ``detections`` 0 uses score threshold 1 (DELETEALL only). The frames are sent from a second
    thread that waits without polling, so nothing in this process competes for a CPU meanwhile.
    """
    from rclpy.parameter import Parameter

    from perspectivenet_ros.detector_node import DetectorNode

    graph = RosGraph()
    try:
        values = {"gravity_source": "fixed", "pitch_deg": math.degrees(record.pitch),
                  "roll_deg": math.degrees(record.roll), "overlay": "off", "input_reliability": "reliable",
                  "max_detections": max(1, detections), "score_threshold": 0.0 if detections else 1.0}
        node = DetectorNode(predictor, context=graph.context, inference_thread=inference_thread,
                            parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
        spinner = _OwnExecutor(node)
        camera = Camera(graph, collect_markers=False)  # only the raw subscription below: no Python deserialising
        received: dict[int, float] = {}
        answered = threading.Condition()

        def on_markers(raw: bytes):
            """Raw CDR: receipt is timed before any deserialisation (a C++ consumer's view)."""
            now = time.perf_counter()
            sec, nanosec = struct.unpack_from("<iI", raw, FIRST_STAMP_OFFSET)
            with answered:
                received[sec * 1_000_000_000 + nanosec] = now
                answered.notify_all()

        graph.io.create_subscription(MarkerArray, "/perspectivenet/markers", on_markers, RELIABLE, raw=True)
        camera.wait_connected()
        rows: list[tuple[float, float, float, float]] = []  # total, inference, processing, glue CPU (ms)

        def feed() -> None:
            try:
                for i in range(WARMUP + frames):
                    hdr = header(graph.next_stamp())
                    stamp = hdr.stamp.sec * 1_000_000_000 + hdr.stamp.nanosec
                    image = rgb_to_image(record.image, hdr)
                    camera.info.publish(camera_info(record.K, WIDTH, HEIGHT, hdr))
                    sent = time.perf_counter()
                    camera.image.publish(image)
                    with answered:
                        if not answered.wait_for(lambda: stamp in received, 60.0):
                            raise RuntimeError(f"no markers for frame {i}")
                    timing = wait_for(lambda: [t[1:] for t in node.stats.recent if t[0] == stamp], 5.0,
                                      "the node's timing of the frame")
                    if i >= WARMUP:
                        inference_s, processing_s, cpu_s = timing[0]
                        rows.append((1e3 * (received[stamp] - sent), 1e3 * inference_s, 1e3 * processing_s,
                                     1e3 * cpu_s))
            finally:
                node.core.stop()

        feeder = threading.Thread(target=feed, daemon=True)
        feeder.start()
        if not inference_thread:
            node.core.serve(until_stopped=True)  # this (main) thread, as the executable does
        feeder.join()
        spinner.close()
        total, inference, processing, glue_cpu = (np.array(c) for c in zip(*rows))
        return {"detections_per_frame": node.stats.snapshot()["detections"] / (WARMUP + frames),
                "publish_to_markers_ms": percentiles(total), "predictor_ms": percentiles(inference),
                "node_overhead_ms": percentiles(total - inference),
                "of_which_in_node_ms": percentiles(processing - inference),  # image callback → markers published
                "of_which_transport_ms": percentiles(total - processing),  # DDS both ways, (de)serialisation
                "worker_cpu_outside_predictor_ms": percentiles(glue_cpu)}
    finally:
        graph.close()


def predictor_alone(predictor, record, frames: int) -> dict:
    """The Predictor called directly in this thread on the frame the node gets (same threads, same settings)."""
    predictor.score_threshold, predictor.max_detections = 0.0, 20
    times = []
    for i in range(WARMUP + frames):
        start = time.perf_counter()
        predictor.predict(record.image, record.K, pitch=record.pitch, roll=record.roll)
        if i >= WARMUP:
            times.append(1e3 * (time.perf_counter() - start))
    return percentiles(times)


def marker_building(predictor, record, repeat: int = 200) -> dict:
    """One frame's 20-detection MarkerArray, ms, best of ``repeat``.

    rclpy message objects + serialisation (the old path) against the CDR the node writes directly (``marker_cdr``).
    """
    from rclpy.serialization import serialize_message

    from perspectivenet_ros.marker_cdr import marker_array_cdr
    from perspectivenet_ros.markers import detection_fields, detections_to_markers

    predictor.score_threshold, predictor.max_detections = 0.0, 20
    detections = predictor.predict(record.image, record.K, pitch=record.pitch, roll=record.roll)
    hdr = header(1_700_000_000_000_000_000)

    def best(fn) -> float:
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            fn()
            times.append(1e3 * (time.perf_counter() - start))
        return round(min(times), 3)

    objects = best(lambda: serialize_message(detections_to_markers(detections, hdr)))
    direct = best(lambda: marker_array_cdr(detection_fields(detections), hdr.stamp.sec, hdr.stamp.nanosec,
                                           hdr.frame_id))
    out = {"detections": len(detections), "rclpy_objects_and_serialize_ms": objects, "cdr_direct_ms": direct,
           "speed_up": round(objects / direct, 2)}
    from perspectivenet_ros import detection_msgs

    if detection_msgs.UNAVAILABLE is None:  # ~/detections and ~/detections_2d: built and serialised per frame
        def vision() -> None:
            d3, d2 = detection_msgs.detection_arrays(detections, hdr)
            serialize_message(d3)
            serialize_message(d2)

        out["vision_msgs_arrays_and_serialize_ms"] = best(vision)  # as rclpy objects
        out["vision_msgs_cdr_direct_ms"] = best(lambda: detection_msgs.detection_arrays_cdr(  # what the node does
            detections, hdr.stamp.sec, hdr.stamp.nanosec, hdr.frame_id))
    return out


def replay_throughput(predictor, bag: Path, folder: Path) -> dict:
    result = {}
    for through in ("direct", "node"):
        out = folder / f"out_{through}"
        options = ReplayOptions(through=through, fast=True, score_threshold=0.0, max_detections=20)
        summary = replay(bag, out, options, predictor=predictor)
        result[through] = {"fps": summary["fps"], "frames": summary["frames_answered"],
                           "seconds": summary["seconds"]}
    result["node_over_direct"] = round(result["node"]["fps"] / result["direct"]["fps"], 3)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--replay-frames", type=int, default=12)
    parser.add_argument("--model", type=Path)
    parser.add_argument("--inference-reps", type=int, default=4,
                        help="alternations of Predictor alone / node (main thread) / node (own thread); "
                             "the ratios are the median over them (one run varies by ~10 %% on this machine)")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads(),
                        help="torch threads (default: torch's own, as the detector executable runs)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        model = args.model or tiny_checkpoint(folder)
        predictor = Predictor.from_checkpoint(model, score_threshold=0.0, max_detections=20)
        records = list(generate(args.replay_frames, 0, SynthConfig(size=(WIDTH, HEIGHT)), 1))
        bag = write_bag(folder / "bench_bag", records)
        report = {
            "image": [WIDTH, HEIGHT], "model": str(args.model or "ModelConfig.tiny() random"),
            "torch_threads": torch.get_num_threads(), "cpu_count": os.cpu_count(),
            "load_average_1min_at_start": round(os.getloadavg()[0], 2),
            "markers": marker_building(predictor, records[0]),
            "node": {f"{n}_detections": node_overhead(predictor, records[0], args.frames, n) for n in (0, 20)},
            "replay": replay_throughput(predictor, bag, folder),
        }
        inference = {}
        for rep in range(args.inference_reps):  # alternated, so load drift hits both alike
            inference.setdefault("predictor_alone_ms", []).append(predictor_alone(predictor, records[0], args.frames))
            for key, own_thread in (("node_main_thread_ms", False), ("node_own_thread_ms", True)):
                inference.setdefault(key, []).append(node_overhead(
                    predictor, records[0], args.frames, 20, inference_thread=own_thread)["predictor_ms"])
        alone = [r["median"] for r in inference["predictor_alone_ms"]]
        for key in ("node_main_thread_ms", "node_own_thread_ms"):
            ratios = [r["median"] / a for r, a in zip(inference[key], alone)]  # each rep against its own baseline
            inference[key.replace("_ms", "_over_predictor")] = round(float(np.median(ratios)), 3)
            inference[key.replace("_ms", "_over_predictor_per_rep")] = [round(x, 3) for x in ratios]
        report["inference"] = inference
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()

"""The embedded default: the shipped model and sample bag, ``make demo``'s replay path, the results regression.

``docs/results/sample_bag.json`` holds the shipped model's figures on the whole sample bag
(written by ``make results``); the regression test recomputes them (``--through direct``,
the Predictor the node calls, without DDS) and must land within 2 points of mAP@0.15.
"""
from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.data.bag import TOPIC_COMPRESSED, TOPIC_IMU, TOPIC_INFO, TOPIC_MARKERS, iter_messages, read_bag
from perspectivenet_core.data.testing import compressed_image_differences, message_differences
from perspectivenet_core.predictor import Predictor, default_checkpoint_path
from perspectivenet_ros.runners import MARKERS_TOPIC, OVERLAY_TOPIC

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import demo  # noqa: E402  tools/demo.py
from sample_bag import FRAMES, MAX_MB, SEED, bag_size_mb, write_sample_bag  # noqa: E402  tools/sample_bag.py

#: Largest shipped model file (MiB), as the recipe enforces.
MAX_MODEL_MB = 25.0
#: How far (absolute, in AP units) the recomputed mAP@0.15 may be from the recorded one. Measured on an
#: AVX2 machine for the sample bag before issue #25's renderer: 0.34914 under its own kernels,
#: ATEN_CPU_CAPABILITY=default and NumPy's baseline alike, equal to the figure recorded on an AVX-512 one
#: (today's bag: 0.210); the tolerance is for a model's detections near a threshold.
MAP_TOLERANCE = 0.02


def test_shipped_model_is_small_and_loads_with_its_config():
    path = default_checkpoint_path()
    assert path == demo.REPO / "perspectivenet_core" / "models" / "default.safetensors" and path.is_file()
    assert path.stat().st_size / 2**20 <= MAX_MODEL_MB
    predictor = Predictor.from_checkpoint()  # None → the shipped file
    assert predictor.class_names == list(CLASSES)
    rec = next(iter(read_bag(demo.SAMPLE_BAG)))
    dets = predictor.predict(rec.load_image(), rec.K, pitch=rec.pitch, roll=rec.roll)
    assert dets.boxes3d.shape == (len(dets), 7) and np.isfinite(dets.boxes3d).all()


def test_sample_bag_is_shipped_small_with_jpeg_camera_imu_and_ground_truth():
    assert bag_size_mb(demo.SAMPLE_BAG) <= MAX_MB
    counts: dict[str, int] = {}
    for topic, _, _, _ in iter_messages(demo.SAMPLE_BAG, deserialize=False):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == {TOPIC_COMPRESSED: FRAMES, TOPIC_INFO: FRAMES, TOPIC_IMU: FRAMES, TOPIC_MARKERS: FRAMES}
    records = list(read_bag(demo.SAMPLE_BAG))
    assert len(records) == FRAMES and all((r.width, r.height) == (640, 480) for r in records)
    assert sum(len(r.objects) for r in records) >= FRAMES  # every scene has annotated objects


@pytest.mark.numerics
def test_make_sample_bag_reproduces_the_shipped_frames(tmp_path):
    """Regenerating the first two frames gives the shipped bag's messages, value for value.

    Not byte for byte: the ground-truth markers' floats come out of NumPy arithmetic whose last
    bits depend on the CPU's kernels (measured: edge and perspective-point coordinates 4e-16 to
    9e-16 m apart between an AVX-512 and an AVX2 machine), and NumPy's baseline kernels move the
    render itself a little (``PIXEL_*`` in data.testing: mean 0.1 levels), so its JPEG bytes differ.
    Floats must agree within ``FLOAT_ATOL`` (1e-9 m), pictures as decoded pixels; topics, stamps,
    strings and integers exactly.
    """
    bag = write_sample_bag(tmp_path / "sample_bag", frames=2, seed=SEED)
    fresh = list(iter_messages(bag))
    shipped = list(itertools.islice(iter_messages(demo.SAMPLE_BAG), len(fresh)))
    assert len(fresh) == 8
    assert [m[:3] for m in fresh] == [m[:3] for m in shipped]  # topic, type, log time
    differences = []
    for (topic, _, t, a), (_, _, _, b) in zip(fresh, shipped):
        compare = compressed_image_differences if topic == TOPIC_COMPRESSED else message_differences
        differences += compare(a, b, path=f"{topic}@{t}")
    assert not differences, "\n".join(differences[:20])


@pytest.mark.slow
def test_demo_replays_through_the_node_into_one_output_folder(tmp_path, capsys):
    out = tmp_path / "demo_output"
    summary = demo.run_sample(out, frames=3, through="node", overlays=2)
    demo.print_summary(summary, out)
    assert summary["frames"] == summary["frames_answered"] == 3 and summary["through"] == "node"
    assert (out / "bag" / "metadata.yaml").is_file()
    topics = {t for t, _, _, _ in iter_messages(out / "bag", deserialize=False)}
    assert {MARKERS_TOPIC, OVERLAY_TOPIC, TOPIC_COMPRESSED, TOPIC_MARKERS} <= topics
    report = json.loads((out / "bag_eval" / "report.json").read_text())
    assert report["replay"]["frames"] == 3 and summary["metric"] == "ap3d@0.15"
    pngs = sorted((out / "overlays").glob("*.png"))
    assert len(pngs) == 2 and [str(p) for p in pngs] == summary["overlays"]
    import cv2

    assert cv2.imread(str(pngs[0])).shape == (480, 640, 3)
    assert json.loads((out / "summary.json").read_text())["detections"] == summary["detections"]
    assert summary["node_inference_ms"] > 0
    printed = capsys.readouterr().out
    assert "frames 3" in printed and "mAP" in printed and "perspective-point error" in printed


@pytest.mark.numerics
@pytest.mark.slow
def test_shipped_model_reaches_the_recorded_sample_bag_map(tmp_path):
    recorded = json.loads((demo.RESULTS_JSON).read_text())
    assert recorded["model_sha256"] == demo.model_sha256(default_checkpoint_path()), \
        f"{demo.RESULTS_JSON} was recorded for another model file: run `make results` after replacing the model"
    summary = demo.run_sample(tmp_path / "out", through="direct", overlays=0,
                              score_threshold=recorded["score_threshold"])
    assert summary["frames"] == recorded["frames"] == FRAMES
    if recorded["mAP"] is None:
        assert summary["mAP"] is None
    else:
        assert summary["mAP"] == pytest.approx(recorded["mAP"], abs=MAP_TOLERANCE), \
            f"mAP@0.15 {summary['mAP']:.4f} vs recorded {recorded['mAP']:.4f}; after a new model run `make results`"


@pytest.mark.slow
@pytest.mark.skipif(not (demo.REAL_DIR / "1" / "img.jpg").is_file(), reason="no photos in data/sunrgbd_samples")
def test_demo_real_writes_an_overlay_per_photo(tmp_path, tiny_checkpoint):
    folder = demo.REAL_DIR
    summary = demo.run_real(tmp_path / "real", folder=folder, model=str(tiny_checkpoint), score_threshold=0.0,
                            pitch_deg=12.0)
    photos = sorted(d for d in folder.iterdir() if (d / "img.jpg").is_file())
    assert summary["frames"] == summary["frames_answered"] == len(photos)
    assert len(list((tmp_path / "real" / "overlays").glob("*.png"))) == len(photos)
    assert "mAP" not in summary and summary["gravity"].startswith("fixed pitch 12")
    ref = summary["reference"]
    assert ref["reference_boxes"] == 45 and 0 <= ref["found"] <= ref["detections"]  # 46 boxes, 1 refrigerator


@pytest.mark.numerics
def test_shipped_model_estimates_its_own_camera():
    """The node's default gravity_source (model) needs the camera head: the shipped model has it
    (a camera-less model is refused: test_ros_detector.py).
    """
    from perspectivenet_core.checkpoint import read_metadata

    assert read_metadata(default_checkpoint_path()).config["camera_head"] is True
    predictor = Predictor.from_checkpoint()
    assert predictor.model.camera_head is not None
    errors = []
    for rec in read_bag(demo.SAMPLE_BAG):
        dets = predictor.predict(rec.load_image(), rec.K)  # no pitch/roll: the learned camera
        errors.append((abs(dets.pitch - rec.pitch), abs(dets.roll - rec.roll)))
    pitch_err, roll_err = np.degrees(np.mean(errors, 0))
    # Measured on today's sample bag (issue #25's renders): 3.8° pitch, 2.6° roll over the 20 frames
    # (docs/results.md; 5.7° / 2.5° on the bag before); the kernels moved the earlier figure by 2e-7°
    # (AVX2, ATEN_CPU_CAPABILITY=default, NumPy's baseline: 5.7224025-5.7224027°).
    assert pitch_err < 8.0 and roll_err < 4.0, (pitch_err, roll_err)


@pytest.mark.slow
def test_detector_with_no_parameters_publishes_boxes_for_the_sample_bag(graph):
    """`ros2 run perspectivenet_ros detector` as it is (shipped model, learned camera, best-effort input)."""
    from perspectivenet_ros.conversions import rgb_to_image
    from perspectivenet_ros.detector_node import DetectorNode
    from perspectivenet_ros.markers import boxes_from_markers
    from perspectivenet_ros.testing import Camera, camera_info, header, stamp_of, wait_for

    node = graph.add(DetectorNode(context=graph.context))  # no parameter overrides at all
    assert node.get_parameter("gravity_source").value == "model"
    camera = Camera(graph)
    camera.wait_connected()
    answered = boxes = 0
    learned = Predictor.from_checkpoint()
    for rec in list(read_bag(demo.SAMPLE_BAG))[:3]:
        hdr = header(graph.next_stamp())
        image, info = rgb_to_image(rec.load_image(), hdr), camera_info(rec.K, rec.width, rec.height, hdr)
        stamp = stamp_of(image)
        for _ in range(5):  # best-effort input (the default) may lose a large frame: send it again
            camera.send(image, info, wait=False)
            try:
                markers = wait_for(lambda: camera.markers.by_stamp(stamp), 5.0, "markers")
                break
            except AssertionError:
                continue
        else:
            raise AssertionError(f"no markers for frame {stamp} after 5 sends")
        answered += 1
        found, _, scores, pitch, _ = boxes_from_markers(markers)
        boxes += len(found)
        assert all(s >= 0.5 for s in scores)  # the default score threshold
        # The pitch the boxes were placed with is the camera head's estimate for this frame (not a fixed 0).
        assert abs(pitch - learned.predict(rec.load_image(), rec.K).pitch) < np.radians(0.5)
        assert abs(pitch) > np.radians(3)
    assert answered == 3 and boxes >= 3

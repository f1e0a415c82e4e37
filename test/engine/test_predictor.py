"""Predictor on a small, randomly initialised real PerspectiveNet (ModelConfig.tiny())."""
import dataclasses

import numpy as np
import pytest
import torch

import perspectivenet_core.predictor as predictor_module

from perspectivenet_core.categories import CLASSES
from perspectivenet_core.checkpoint import load_model, make_provenance, save_checkpoint
from perspectivenet_core.geometry import box_corners, level_to_camera, scale_intrinsics, scale_points
from perspectivenet_core.model import ModelConfig, build_model
from perspectivenet_core.predictor import Detections, Predictor, default_checkpoint_path

K0 = np.array([[150.0, 0.0, 84.5], [0.0, 150.0, 63.5], [0.0, 0.0, 1.0]])  # for a 170 x 128 image


def _image(h, w, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.integers(0, 256, (8, 8, 3)).astype(np.float64)  # smooth blobs rather than pure noise
    ys, xs = np.linspace(0, 7, h), np.linspace(0, 7, w)
    img = base[np.round(ys).astype(int)][:, np.round(xs).astype(int)]
    return np.clip(img + rng.normal(0, 20, (h, w, 3)), 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    cfg = ModelConfig.tiny()
    model = build_model(cfg)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.safetensors"
    save_checkpoint(path, model, config=cfg, class_names=CLASSES, provenance=make_provenance(iterations=0))
    return path, model


@pytest.fixture(scope="module")
def predictor(checkpoint):
    return Predictor.from_checkpoint(checkpoint[0], score_threshold=0.0)


def _assert_same(a: Detections, b: Detections, atol=0.0):
    assert len(a) == len(b)
    for f in dataclasses.fields(Detections):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_allclose(x, y, rtol=0, atol=atol, err_msg=f.name)
        else:
            assert x == pytest.approx(y, abs=atol) if isinstance(x, float) else x == y, f.name


def test_checkpoint_round_trip_identical_predictions(checkpoint, predictor):
    path, model = checkpoint
    loaded, meta = load_model(path)
    in_memory = Predictor(model, meta)  # the model that was saved, not the file
    in_memory.score_threshold = 0.0
    img = _image(128, 170)
    a = in_memory.predict(img, K0, 0.1, -0.05)
    b = predictor.predict(img, K0, 0.1, -0.05)
    assert len(a) > 0
    _assert_same(a, b)
    for k, v in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[k], v), k


def test_output_shapes_and_dtypes(predictor):
    d = predictor.predict(_image(128, 170), K0, 0.2, 0.0)
    n = len(d)
    assert 0 < n <= predictor.max_detections
    assert d.class_ids.shape == (n,) and d.class_ids.dtype == np.int64
    assert d.class_ids.min() >= 0 and d.class_ids.max() < len(CLASSES)
    assert d.class_names == [CLASSES[i] for i in d.class_ids]
    assert d.scores.shape == (n,) and d.scores.dtype == np.float32 and np.all(np.diff(d.scores) <= 1e-6)
    assert d.boxes2d.shape == (n, 4) and d.points.shape == (n, 9, 2) and d.boxes3d.shape == (n, 7)
    assert d.corners_cam.shape == (n, 8, 3) and d.corners_cam.dtype == np.float32
    assert (d.pitch, d.roll) == (pytest.approx(0.2), 0.0)
    expected = level_to_camera(box_corners(d.boxes3d.astype(np.float64)), 0.2, 0.0)
    np.testing.assert_allclose(d.corners_cam, expected, atol=1e-5)


def test_outputs_are_in_input_pixels_exactly(predictor):
    """A 2x nearest-upsampled image (K scaled alike) reaches the network as the same tensor, so its
    detections are the small image's mapped by u -> 2(u + 1/2) - 1/2.
    """
    small = _image(128, 170, seed=3)  # the tiny model's native size: no resize
    big = np.repeat(np.repeat(small, 2, axis=0), 2, axis=1)
    K_big = scale_intrinsics(K0, 2.0, 2.0)
    a, b = predictor.predict(small, K0, 0.1, 0.0), predictor.predict(big, K_big, 0.1, 0.0)
    assert len(a) == len(b) > 0
    np.testing.assert_allclose(b.boxes2d, scale_points(a.boxes2d.reshape(-1, 2, 2), 2.0, 2.0).reshape(-1, 4),
                               atol=2e-3)
    np.testing.assert_allclose(b.points, scale_points(a.points, 2.0, 2.0), atol=2e-3)
    np.testing.assert_allclose(b.boxes3d, a.boxes3d, atol=1e-4)
    np.testing.assert_array_equal(b.class_ids, a.class_ids)


@pytest.mark.parametrize("w,h", [(730, 530), (640, 480)])
def test_any_input_size(predictor, w, h):
    K = np.array([[0.9 * w, 0, (w - 1) / 2], [0, 0.9 * w, (h - 1) / 2], [0, 0, 1.0]])
    d = predictor.predict(_image(h, w, seed=w), K, 0.1, 0.02)
    assert len(d) > 0
    x1, y1, x2, y2 = d.boxes2d.T
    assert np.all(x1 >= -0.5) and np.all(y1 >= -0.5) and np.all(x1 < x2) and np.all(y1 < y2)
    assert np.all(x2 <= w - 0.5) and np.all(y2 <= h - 0.5)  # inside the input frame
    assert x2.max() > 1.5 * predictor.config.max_size, "boxes look like the model's resized pixels"
    centres = d.points[:, 0]  # projected centres lie in their extended RoIs
    bw, bh = x2 - x1, y2 - y1
    assert np.all(centres[:, 0] >= x1 - bw / 2 - 1e-3) and np.all(centres[:, 0] <= x2 + bw / 2 + 1e-3)
    assert np.all(centres[:, 1] >= y1 - bh / 2 - 1e-3) and np.all(centres[:, 1] <= y2 + bh / 2 + 1e-3)


def test_predict_batch_equals_predict(predictor):
    images = [_image(128, 170, 1), _image(480, 640, 2), _image(128, 170, 4)]
    Ks = [K0, np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]]), K0]
    pitches, rolls = [0.1, 0.0, -0.1], [0.0, 0.05, 0.0]
    batch = predictor.predict_batch(images, Ks, pitches, rolls)
    assert len(batch) == 3
    for img, K, p, r, d in zip(images, Ks, pitches, rolls, batch):
        _assert_same(d, predictor.predict(img, K, p, r), atol=1e-4)


def test_input_validation(predictor):
    img = _image(128, 170)
    cases = [
        (dict(image_rgb=img.astype(np.float32)), "float32"),
        (dict(image_rgb=img[..., 0]), r"\(128, 170\)"),
        (dict(image_rgb=np.zeros((128, 170, 4), np.uint8)), r"\(128, 170, 4\)"),
        (dict(K=np.eye(4)), r"3x3.*\(4, 4\)"),
        (dict(K=np.where(np.eye(3) > 0, np.nan, 0)), "finite"),
        (dict(K=K0 * np.array([[-1], [1], [1]])), "positive focal"),
        (dict(pitch=0.1, roll=None), "both pitch and roll"),
        (dict(pitch=None, roll=None), "no camera head"),
        (dict(pitch=float("inf")), "finite"),
    ]
    for change, pattern in cases:
        args = dict(image_rgb=img, K=K0, pitch=0.0, roll=0.0)
        args.update(change)
        with pytest.raises(ValueError, match=pattern):
            predictor.predict(**args)
    with pytest.raises(ValueError, match="2 images but 1 K"):
        predictor.predict_batch([img, img], [K0], [0.0, 0.0], [0.0, 0.0])


def test_options(checkpoint):
    p = Predictor.from_checkpoint(checkpoint[0], score_threshold=0.0, nms_iou=0.3, max_detections=5,
                                  input_short_side=96)
    assert (p.score_threshold, p.nms_iou, p.max_detections, p.input_short_side) == (0.0, 0.3, 5, 96)
    assert len(p.predict(_image(128, 170), K0, 0.0, 0.0)) <= 5
    p.input_short_side = None
    assert p.input_short_side == ModelConfig.tiny().min_size
    for name, value in (("score_threshold", 1.5), ("nms_iou", 0.0), ("max_detections", 0)):
        with pytest.raises(ValueError, match=name):
            setattr(p, name, value)
    assert p.class_names == list(CLASSES) and p.device == torch.device("cpu")
    assert Predictor.from_checkpoint(checkpoint[0], device="auto").device.type in ("cpu", "cuda")


def test_missing_default_checkpoint_is_explained(monkeypatch):
    path = default_checkpoint_path()
    assert path.name == "default.safetensors" and path.parent.name == "models"
    # The shipped file exists in this checkout; point the default at a missing one instead.
    monkeypatch.setattr(predictor_module, "DEFAULT_CHECKPOINT", "models/missing.safetensors")
    missing = default_checkpoint_path()
    assert not missing.exists()
    with pytest.raises(FileNotFoundError, match="perspectivenet-train") as info:
        Predictor.from_checkpoint()
    assert str(missing) in str(info.value)


def test_detections_select_and_of_classes_keep_every_field_aligned():
    from perspectivenet_core.predictor import Detections

    n = 4
    det = Detections(class_ids=np.arange(n), class_names=["chair", "table", "chair", "bed"],
                     scores=np.array([0.9, 0.8, 0.7, 0.6], np.float32), boxes2d=np.arange(n * 4.0).reshape(n, 4),
                     points=np.arange(n * 18.0).reshape(n, 9, 2), boxes3d=np.arange(n * 7.0).reshape(n, 7),
                     corners_cam=np.arange(n * 24.0).reshape(n, 8, 3), pitch=0.2, roll=0.01)
    chairs = det.of_classes(["chair", "sofa"])
    assert chairs.class_names == ["chair", "chair"] and chairs.class_ids.tolist() == [0, 2]
    for field in ("scores", "boxes2d", "points", "boxes3d", "corners_cam"):
        np.testing.assert_array_equal(getattr(chairs, field), getattr(det, field)[[0, 2]])
    assert (chairs.pitch, chairs.roll) == (0.2, 0.01)
    assert det.of_classes([]) is det and len(det.of_classes(["sofa"])) == 0
    assert det.select(np.array([3, 1])).class_names == ["bed", "table"]
    with pytest.raises(ValueError, match="mask of 3 for 4"):
        det.select(np.ones(3, bool))

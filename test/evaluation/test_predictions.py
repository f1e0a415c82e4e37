"""Results JSON: round trip, Omni3D-only records, bbox formats, and errors naming file/record/field."""
import json

import numpy as np
import pytest
from perspectivenet_core.evaluation.testing import box_at, dets, dets_from_gt, make_image, make_object, random_scene

from perspectivenet_core.evaluation.evaluator import evaluate
from perspectivenet_core.evaluation.predictions import (
    PredictionFormatError, from_detections, read_predictions, write_predictions,
)

OMNI3D_ONLY = ("box3d_level", "perspective_points", "pitch", "roll")


@pytest.fixture
def scene():
    rng = np.random.default_rng(0)
    gt = [random_scene(rng, i, 4) for i in (3, 5, 9)]
    return gt, [dets_from_gt(rec, rng, noise=0.05) for rec in gt]


def test_round_trip(tmp_path, scene):
    gt, detections = scene
    path = write_predictions(tmp_path / "pred.json", [r.image_id for r in gt], detections)
    read = read_predictions(path, gt)
    assert sorted(read) == [3, 5, 9]
    for rec, det in zip(gt, detections):
        ref = from_detections(rec.image_id, det, rec)
        got = read[rec.image_id]
        assert got.class_names == ref.class_names
        for field in ("scores", "boxes2d", "boxes3d", "points", "depth"):
            np.testing.assert_allclose(getattr(got, field), getattr(ref, field), atol=1e-9, err_msg=field)
        assert got.pitch == pytest.approx(rec.pitch)


def test_omni3d_only_records_are_rebuilt(tmp_path, scene):
    gt, detections = scene
    path = write_predictions(tmp_path / "pred.json", [r.image_id for r in gt], detections)
    records = json.loads(path.read_text())
    for r in records:
        for key in OMNI3D_ONLY:
            del r[key]
        x1, y1, x2, y2 = r["bbox"]
        r["bbox"] = [x1, y1, x2 - x1, y2 - y1]  # COCO / Omni3D layout
    (tmp_path / "omni.json").write_text(json.dumps(records))
    read = read_predictions(tmp_path / "omni.json", gt, bbox_format="xywh")
    full = read_predictions(path, gt)
    for i in (3, 5, 9):
        np.testing.assert_allclose(read[i].boxes3d, full[i].boxes3d, atol=1e-9)
        np.testing.assert_allclose(read[i].boxes2d, full[i].boxes2d, atol=1e-9)
        np.testing.assert_allclose(read[i].points, full[i].points, atol=1e-6)  # projected with the GT's K
        assert read[i].pitch is None
    assert evaluate(gt, read)["ap3d@0.15"]["mAP"] == pytest.approx(evaluate(gt, full)["ap3d@0.15"]["mAP"])


def test_category_id_through_the_ground_truth_table(tmp_path):
    gt = [make_image(1, [make_object("chair", box_at(0, 5))])]
    path = write_predictions(tmp_path / "p.json", [1], [dets(["chair"], [box_at(0, 5)], [0.9])])
    records = json.loads(path.read_text())
    del records[0]["category_name"]
    records[0]["category_id"] = 42
    (tmp_path / "q.json").write_text(json.dumps(records))
    assert read_predictions(tmp_path / "q.json", gt, categories={42: "Chair"})[1].class_names == ["chair"]
    with pytest.raises(PredictionFormatError, match=r"q\.json: record 0 \(image_id 1\): field 'category_id'"):
        read_predictions(tmp_path / "q.json", gt)


def _bad_file(tmp_path, mutate):
    gt = [make_image(1, [make_object("chair", box_at(0, 5))]), make_image(2, [])]
    det = dets(["chair", "chair"], [box_at(0, 5), box_at(1, 5)], [0.9, 0.8])
    path = write_predictions(tmp_path / "p.json", [1], [det])
    records = json.loads(path.read_text())
    mutate(records)
    (tmp_path / "bad.json").write_text(json.dumps(records))  # NaN is written as the bare token NaN
    return tmp_path / "bad.json", gt


@pytest.mark.parametrize("mutate, pattern", [
    (lambda r: r[1].pop("score"), r"record 1 \(image_id 1\): field 'score' is missing"),
    (lambda r: r[1].update(image_id=77), r"record 1 \(image_id 77\): field 'image_id' = 77 names no image"),
    (lambda r: r[0].update(category_name="unicorn"), r"record 0 \(image_id 1\): field 'category_name' = 'unicorn'"),
    (lambda r: r[1]["box3d_level"].__setitem__(2, float("nan")), r"record 1 \(image_id 1\): field 'box3d_level'.*NaN"),
    (lambda r: r[1].update(pitch=0.5), r"record 1 \(image_id 1\): field 'pitch' = 0.5 differs"),
    (lambda r: r[0].update(bbox=[5, 5, 1, 1]), r"record 0 \(image_id 1\): field 'bbox'.*x2 < x1"),
    (lambda r: [r[0].pop(k) for k in OMNI3D_ONLY + ("R_cam",)], r"record 0 \(image_id 1\): field 'R_cam' is missing"),
    (lambda r: r[0].update(dimensions=[1, -1, 1]) or r[0].pop("box3d_level"),
     r"record 0 \(image_id 1\): field 'dimensions'.*non-positive"),
])
def test_malformed_records_name_file_record_and_field(tmp_path, mutate, pattern):
    path, gt = _bad_file(tmp_path, mutate)
    with pytest.raises(PredictionFormatError, match=r"bad\.json: " + pattern):
        read_predictions(path, gt)


def test_malformed_files(tmp_path):
    gt = [make_image(1, [])]
    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(PredictionFormatError, match=r"a\.json: not valid JSON"):
        read_predictions(tmp_path / "a.json", gt)
    (tmp_path / "b.json").write_text('{"annotations": []}')
    with pytest.raises(PredictionFormatError, match=r"b\.json: top level must be a list"):
        read_predictions(tmp_path / "b.json", gt)
    with pytest.raises(PredictionFormatError, match=r"c\.json: no such file"):
        read_predictions(tmp_path / "c.json", gt)


def test_unknown_categories_can_be_counted_and_skipped(tmp_path):
    from collections import Counter

    gt = [make_image(1, [make_object("chair", box_at(0, 5))])]
    det = dets(["chair", "chair"], [box_at(0, 5), box_at(1, 5)], [0.9, 0.8])
    path = write_predictions(tmp_path / "p.json", [1], [det])
    records = json.loads(path.read_text())
    records[1]["category_name"] = "books"  # an Omni3D category without a counterpart
    path.write_text(json.dumps(records))
    with pytest.raises(PredictionFormatError, match=r"record 1 \(image_id 1\): field 'category_name' = 'books'"):
        read_predictions(path, gt)
    skipped = Counter()
    read = read_predictions(path, gt, skipped=skipped)
    assert skipped == {"books": 1} and read[1].class_names == ["chair"]


def test_missing_points_are_projected_from_our_level_boxes(tmp_path, scene):
    gt, detections = scene
    path = write_predictions(tmp_path / "pred.json", [r.image_id for r in gt], detections)
    records = json.loads(path.read_text())
    for r in records[::2]:
        del r["perspective_points"]
    (tmp_path / "half.json").write_text(json.dumps(records))
    full, half = read_predictions(path, gt), read_predictions(tmp_path / "half.json", gt)
    for i in full:
        np.testing.assert_allclose(half[i].points, full[i].points, atol=1e-6)  # the written points are projections

"""Perspective-point, 3D attribute and camera errors on constructed cases."""
import math

import numpy as np
import pytest
from perspectivenet_core.evaluation.testing import PITCH, ROLL, Dets, box_at, dets, make_image, make_object

from perspectivenet_core.evaluation.errors import angle_error_deg, box_errors, perspective_point_errors
from perspectivenet_core.evaluation.evaluator import evaluate
from perspectivenet_core.geometry import R_cl, camera_to_level, rot_y


def test_perspective_point_error_by_hand():
    gt = np.zeros((2, 9, 2))
    pred = gt.copy()
    pred[0] += (3.0, 4.0)  # every point 5 px off
    pred[1, 0] = (6.0, 8.0)  # only the centre, 10 px off → mean 10/9
    err = perspective_point_errors(pred, gt)
    np.testing.assert_allclose(err.mean(1), [5.0, 10 / 9])
    with pytest.raises(ValueError, match=r"\(N, 9, 2\)"):
        perspective_point_errors(np.zeros((1, 8, 2)), np.zeros((1, 8, 2)))


def test_box_errors_by_hand():
    gt = np.array([[0.0, 0.0, 4.0, 1.0, 2.0, 1.0, math.radians(179)]])
    pred = np.array([[0.3, 0.0, 4.4, 1.1, 1.8, 1.0, math.radians(-179)]])
    e = box_errors(pred, gt)
    assert e["center_m"][0] == pytest.approx(0.5)
    assert e["distance_m"][0] == pytest.approx(math.hypot(0.3, 4.4) - 4.0)
    assert e["distance_rel"][0] == pytest.approx((math.hypot(0.3, 4.4) - 4.0) / 4.0)
    np.testing.assert_allclose(e["size_m"][0], [0.1, 0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(e["size_rel"][0], [0.1, 0.1, 0.0], atol=1e-12)
    assert e["yaw_deg"][0] == pytest.approx(2.0)  # across ±180°
    turned = gt + [0, 0, 0, 0, 0, 0, math.radians(170)]
    e = box_errors(turned, gt)
    assert e["yaw_deg"][0] == pytest.approx(170.0) and e["yaw_sym_deg"][0] == pytest.approx(10.0)
    assert angle_error_deg(np.array([0.0]), np.array([2 * math.pi + 0.01]))[0] == pytest.approx(math.degrees(0.01))


def test_errors_through_evaluate():
    boxes = [box_at(-1, 5), box_at(1, 6)]
    gt = [make_image(0, [make_object("chair", b) for b in boxes])]
    d = dets(["chair", "chair"], boxes, [0.9, 0.8])
    d.points = d.points + (3.0, 4.0)  # 5 px on every point, same boxes
    report = evaluate(gt, {0: d})
    for key in ("match_2d@0.5", "match_3d@0.15"):
        e = report["errors"][key]
        assert e["n_pairs"] == 2
        assert e["pp_px"]["mean"] == pytest.approx(5.0)
        assert e["pp_px_coord_mae"] == pytest.approx(3.5)
        assert e["center_m"]["mean"] == pytest.approx(0.0, abs=1e-9)
        assert sum(e["pp_hist"]["counts"]) == 2
    assert report["camera"]["pitch_deg"]["mean"] == pytest.approx(0.0, abs=1e-9)


def test_gravity_error_keeps_the_camera_frame_centre():
    """A prediction with another pitch is compared in the GT's level frame by its camera-frame centre."""
    box = box_at(0.2, 5.0, (1.0, 1.0, 1.5), yaw=0.4)
    gt = [make_image(0, [make_object("sofa", box)])]
    center_cam = R_cl(np.array(PITCH), np.array(ROLL)) @ box[:3]
    R_cam = R_cl(np.array(PITCH), np.array(ROLL)) @ rot_y(np.array(box[6]))
    pitch = PITCH + math.radians(3.0)
    own_centre = camera_to_level(center_cam[None], np.array(pitch), np.array(ROLL))[0]
    R_own = R_cl(np.array(pitch), np.array(ROLL)).T @ R_cam
    own_box = np.array([*own_centre, *box[3:6], math.atan2(R_own[0, 2], R_own[0, 0])])
    d = dets(["sofa"], [own_box], [0.9], pitch=pitch, roll=ROLL)
    report = evaluate(gt, {0: d})
    e = report["errors"]["match_3d@0.15"]
    assert e["center_m"]["mean"] == pytest.approx(0.0, abs=1e-9)
    assert e["yaw_deg"]["mean"] < 0.5
    assert report["camera"]["pitch_deg"]["mean"] == pytest.approx(3.0)
    assert report["camera"]["roll_deg"]["mean"] == pytest.approx(0.0, abs=1e-9)
    assert report["ap3d@0.5"]["per_class"]["sofa"] == 1.0


def test_detections_with_bad_values_are_rejected():
    gt = [make_image(7, [make_object("chair", box_at(0, 5))])]
    d = dets(["chair"], [box_at(0, 5)], [0.9])
    bad = Dets(d.class_names, np.array([np.nan]), d.boxes2d, d.points, d.boxes3d)
    with pytest.raises(ValueError, match=r"image_id 7.*'scores'.*NaN"):
        evaluate(gt, {7: bad})
    with pytest.raises(ValueError, match=r"image_id 8 names no image"):
        evaluate(gt, {8: d})
    unknown = Dets(["unicorn"], d.scores, d.boxes2d, d.points, d.boxes3d)
    with pytest.raises(ValueError, match=r"'unicorn' is not a known category"):
        evaluate(gt, {7: unknown})


def test_ground_truth_with_nan_is_rejected():
    obj = make_object("chair", box_at(0, 5))
    obj.box3d = obj.box3d.copy()
    obj.box3d[3] = np.nan
    with pytest.raises(ValueError, match=r"ground truth image 4: object 0 \(chair\): field 'box3d'"):
        evaluate([make_image(4, [obj])], {})


def test_report_error_keys_come_from_one_place():
    from perspectivenet_core.evaluation import errors_key, main_errors

    assert errors_key("2d", 0.5) == "match_2d@0.5" and errors_key("3d", 0.15) == "match_3d@0.15"
    with pytest.raises(ValueError, match="kind"):
        errors_key("4d", 0.5)
    report = {"config": {"iou2d_threshold": 0.7}, "errors": {"match_2d@0.7": {"n_pairs": 3}, "match_2d@0.5": {}}}
    assert main_errors(report) == {"n_pairs": 3}  # the report's own threshold, not a hard-coded 0.5

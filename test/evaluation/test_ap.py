"""Average precision and matching: hand-computed cases, duplicates, ties, ignore rules, classes."""
import numpy as np
import pytest
from perspectivenet_core.evaluation.testing import box_at, dets, dets_from_gt, make_image, make_object, random_scene

from perspectivenet_core.evaluation.ap import coco_ap, pr_curve, voc_ap
from perspectivenet_core.evaluation.evaluator import EvalConfig, evaluate
from perspectivenet_core.evaluation.matching import MatchRow, RowSet, match_image, match_same_class

#: Reference values (by hand, Monte-Carlo): `make test-kernels` reruns them under other kernels.
pytestmark = pytest.mark.numerics


def test_voc_and_coco_ap_by_hand():
    # 3 GT; detections TP, TP, FP, FP, TP: recall ⅓ ⅔ ⅔ ⅔ 1, precision 1 1 ⅔ ½ ⅗;
    # monotone precision 1 1 ⅗ ⅗ ⅗ → VOC AP = ⅓·1 + ⅓·1 + ⅓·⅗ = 0.8667.
    tp = np.array([1, 1, 0, 0, 1], bool)
    p, r = pr_curve(np.array([0.9, 0.8, 0.7, 0.6, 0.5]), tp, np.zeros(5, bool), 3)
    np.testing.assert_allclose(r, [1 / 3, 2 / 3, 2 / 3, 2 / 3, 1])
    np.testing.assert_allclose(p, [1, 1, 2 / 3, 1 / 2, 3 / 5])
    assert voc_ap(p, r, 3) == pytest.approx(0.8 + 1 / 15)
    # COCO 101 points: r ≤ ⅔ (67 points: 0 … 0.66) → 1; r in 0.67 … 1 (34 points) → 0.6.
    assert coco_ap(p, r, 3) == pytest.approx((67 * 1 + 34 * 0.6) / 101)
    # Half the objects found at precision 1, nothing else: VOC 0.5, COCO 51/101.
    assert voc_ap(np.array([1.0]), np.array([0.5]), 2) == pytest.approx(0.5)
    assert coco_ap(np.array([1.0]), np.array([0.5]), 2) == pytest.approx(51 / 101)


def test_no_detections_and_no_ground_truth():
    assert voc_ap(np.zeros(0), np.zeros(0), 4) == 0.0
    assert coco_ap(np.zeros(0), np.zeros(0), 4) == 0.0
    assert np.isnan(voc_ap(np.array([0.0]), np.array([np.nan]), 0))


def test_ties_do_not_depend_on_order():
    # One GT; a TP and an FP with the same score: one curve point (recall 1, precision ½).
    for tp in ([True, False], [False, True]):
        p, r = pr_curve(np.array([0.5, 0.5]), np.array(tp), np.zeros(2, bool), 1)
        np.testing.assert_allclose(p, [0.5])
        np.testing.assert_allclose(r, [1.0])
        assert voc_ap(p, r, 1) == pytest.approx(0.5)


def test_ignored_detections_leave_the_curve():
    p, r = pr_curve(np.array([0.9, 0.8, 0.7]), np.array([False, True, False]), np.array([True, False, False]), 1)
    np.testing.assert_allclose(p, [1.0, 0.5])
    np.testing.assert_allclose(r, [1.0, 1.0])


def test_perfect_predictions_give_one_everywhere():
    rng = np.random.default_rng(0)
    gt = [random_scene(rng, i, 6) for i in range(20)]
    report = evaluate(gt, {rec.image_id: dets_from_gt(rec, rng) for rec in gt})
    for key in ("ap3d@0.15", "ap3d@0.25", "ap3d@0.5", "ap2d@0.5"):
        assert report[key]["mAP"] == pytest.approx(1.0)
        assert all(v == pytest.approx(1.0) for v in report[key]["per_class"].values())
    assert report["omni3d"]["summary"]["AP3D"] == pytest.approx(1.0)
    assert report["omni3d"]["summary"]["AP2D"] == pytest.approx(1.0)
    errors = report["errors"]["match_2d@0.5"]
    assert errors["n_pairs"] == 120 and errors["pp_px"]["mean"] == pytest.approx(0.0, abs=1e-9)
    assert errors["center_m"]["mean"] == pytest.approx(0.0, abs=1e-9)


def test_duplicate_is_a_false_positive():
    gt = [make_image(0, [make_object("chair", box_at(-1, 5)), make_object("chair", box_at(1, 5))])]
    # Scores .9 on chair 1, .8 on chair 1 again, .7 on chair 2: TP FP TP →
    # recall ½ ½ 1, precision 1 ½ ⅔ → VOC AP = ½·1 + ½·⅔ = 0.8333.
    d = dets(["chair"] * 3, [box_at(-1, 5), box_at(-1.05, 5), box_at(1, 5)], [0.9, 0.8, 0.7])
    report = evaluate(gt, {0: d})
    assert report["ap3d@0.15"]["per_class"]["chair"] == pytest.approx(0.5 + 1 / 3)


def test_greedy_takes_the_best_unmatched_ground_truth():
    rows = RowSet([MatchRow("3d", 0.15)])
    ious = {"3d": np.array([[0.6, 0.3], [0.5, 0.0]])}
    m = match_image(rows, ious, np.array([0.9, 0.8]), np.full(2, 5.0), np.zeros(2, bool), np.full(2, 5.0))
    np.testing.assert_array_equal(m.gt_index[0], [0, -1])  # the second finds its only candidate taken
    np.testing.assert_array_equal(m.tp[0], [True, False])


def test_regular_ground_truth_is_preferred_over_ignored():
    rows = RowSet([MatchRow("3d", 0.15)])
    ious = {"3d": np.array([[0.9, 0.4]])}
    m = match_image(rows, ious, np.array([0.9]), np.array([5.0]), np.array([True, False]), np.full(2, 5.0))
    assert m.gt_index[0, 0] == 1 and m.tp[0, 0] and not m.ignored[0, 0]
    # Only the ignored object in reach: the detection is ignored, neither TP nor FP.
    m = match_image(rows, {"3d": np.array([[0.9, 0.0]])}, np.array([0.9]), np.array([5.0]),
                    np.array([True, False]), np.full(2, 5.0))
    assert m.gt_index[0, 0] == 0 and not m.tp[0, 0] and m.ignored[0, 0]
    assert m.n_gt[0] == 1


def test_rows_and_classes_batched_equal_one_at_a_time():
    rng = np.random.default_rng(1)
    D, G = 12, 8
    rows = [MatchRow("3d", t) for t in (0.1, 0.3, 0.5)] + [MatchRow("2d", 0.5, (0.0, 6.0), 3)]
    ious = {"3d": rng.uniform(0, 1, (D, G)) * (rng.uniform(size=(D, G)) > 0.5), "2d": rng.uniform(0, 1, (D, G))}
    scores, det_depth = rng.uniform(size=D).round(1), rng.uniform(2, 9, D)
    gt_ignore, gt_depth = rng.uniform(size=G) > 0.7, rng.uniform(2, 9, G)
    dc, gc = rng.integers(0, 3, D), rng.integers(0, 3, G)
    both = match_image(RowSet(rows), ious, scores, det_depth, gt_ignore, gt_depth, dc, gc)
    for k, row in enumerate(rows):
        for c in range(3):
            di, gi = np.nonzero(dc == c)[0], np.nonzero(gc == c)[0]
            one = match_image(RowSet([row]), {kk: v[np.ix_(di, gi)] for kk, v in ious.items()}, scores[di],
                              det_depth[di], gt_ignore[gi], gt_depth[gi])
            np.testing.assert_array_equal(both.tp[k, di], one.tp[0])
            np.testing.assert_array_equal(both.ignored[k, di], one.ignored[0])
            expect = np.where(one.gt_index[0] >= 0, gi[np.clip(one.gt_index[0], 0, None)], -1)
            np.testing.assert_array_equal(both.gt_index[k, di], expect)


def test_max_dets_cap_ignores_lower_ranked_detections():
    rows = RowSet([MatchRow("3d", 0.1, None, 1)])
    m = match_image(rows, {"3d": np.array([[0.0], [0.9]])}, np.array([0.9, 0.5]), np.full(2, 5.0),
                    np.zeros(1, bool), np.full(1, 5.0))
    np.testing.assert_array_equal(m.ignored[0], [False, True])
    np.testing.assert_array_equal(m.tp[0], [False, False])


def test_class_without_predictions_scores_zero_and_classes_without_gt_are_left_out():
    gt = [make_image(0, [make_object("chair", box_at(-1, 5)), make_object("bed", box_at(1, 5, (2, 1, 2)))])]
    report = evaluate(gt, {0: dets(["chair", "lamp"], [box_at(-1, 5), box_at(3, 5)], [0.9, 0.8])})
    ap = report["ap3d@0.15"]
    assert ap["per_class"] == {"bed": 0.0, "chair": 1.0}
    assert ap["mAP"] == pytest.approx(0.5)
    assert ap["main_classes"]["lamp"] is None and ap["main_classes"]["sofa"] is None
    assert ap["main_mAP"] == pytest.approx(0.5)
    assert report["counts"]["predictions_per_class"] == {"chair": 1, "lamp": 1}


def test_empty_predictions_and_empty_images():
    gt = [make_image(0, [make_object("chair", box_at(0, 5))]), make_image(1, [])]
    report = evaluate(gt, {})
    assert report["ap3d@0.15"]["per_class"] == {"chair": 0.0}
    assert report["errors"]["match_2d@0.5"]["n_pairs"] == 0
    assert report["errors"]["match_2d@0.5"]["pp_px"]["mean"] is None
    nothing = evaluate([], {})
    assert nothing["main"]["mAP"] is None and nothing["omni3d"]["summary"]["AP3D"] is None


def test_ignore_rules_flag_visibility_truncation():
    objs = [make_object("chair", box_at(-1.5, 5)), make_object("chair", box_at(0, 5), ignore=True),
            make_object("chair", box_at(1.5, 5), visibility=0.2), make_object("chair", box_at(3, 5), truncation=0.8)]
    gt = [make_image(0, objs)]
    d = dets(["chair"] * 4, [o.box3d for o in objs], [0.9, 0.8, 0.7, 0.6])
    cfg = EvalConfig(min_visibility=0.5, max_truncation=0.5)
    report = evaluate(gt, {0: d}, cfg)
    assert report["counts"]["gt_ignored"] == {"flag": 1, "visibility": 1, "truncation": 1}
    assert report["ap3d@0.15"]["n_gt"] == {"chair": 1}
    assert report["ap3d@0.15"]["per_class"]["chair"] == pytest.approx(1.0)  # matched-to-ignored: not FP
    # Without the thresholds only the flag ignores: 3 regular objects, all found.
    report = evaluate(gt, {0: d})
    assert report["ap3d@0.15"]["n_gt"] == {"chair": 3}
    # Missing the regular object: recall 0 over the one regular GT.
    report = evaluate(gt, {0: dets(["chair"], [objs[1].box3d], [0.9])}, cfg)
    assert report["ap3d@0.15"]["per_class"]["chair"] == 0.0


def test_bins_are_merged():
    gt = [make_image(0, [make_object("recycle_bin", box_at(0, 5, (0.4, 0.6, 0.4)))])]
    d = dets(["garbage_bin"], [box_at(0, 5, (0.4, 0.6, 0.4))], [0.9])
    merged = evaluate(gt, {0: d})
    assert merged["ap3d@0.15"]["per_class"] == {"bin": 1.0}
    assert merged["ap3d@0.15"]["main_classes"]["bin"] == 1.0
    apart = evaluate(gt, {0: d}, EvalConfig(merge_classes=False))
    assert apart["ap3d@0.15"]["per_class"] == {"recycle_bin": 0.0}


def test_omni3d_depth_ranges():
    near, medium = box_at(0, 5), box_at(0, 20, (2, 1, 2))
    gt = [make_image(0, [make_object("chair", near), make_object("chair", medium)], pitch=0.0, roll=0.0)]
    report = evaluate(gt, {0: dets(["chair", "chair"], [near, medium], [0.9, 0.8], pitch=0.0, roll=0.0)})
    s = report["omni3d"]["summary"]
    assert s["AP3D"] == pytest.approx(1.0) and s["AP3D-N"] == pytest.approx(1.0) and s["AP3D-M"] == pytest.approx(1.0)
    assert s["AP3D-F"] is None
    # Only the near object detected: near AP 1, medium AP 0, overall recall ½.
    report = evaluate(gt, {0: dets(["chair"], [near], [0.9], pitch=0.0, roll=0.0)})
    s = report["omni3d"]["summary"]
    assert s["AP3D-N"] == pytest.approx(1.0) and s["AP3D-M"] == 0.0
    assert s["AP3D"] == pytest.approx(51 / 101)


def _greedy_loop(iou, scores, det_class, gt_class, threshold):
    """Plain reference: by decreasing score, the untaken same-class GT of best IoU ≥ threshold (first on ties)."""
    out, taken = np.full(len(scores), -1), set()
    for d in sorted(range(len(scores)), key=lambda d: -scores[d]):
        same = [j for j in range(len(gt_class)) if gt_class[j] == det_class[d] and j not in taken
                and iou[d, j] >= threshold]
        if same:
            out[d] = max(same, key=lambda j: iou[d, j])
            taken.add(out[d])
    return out


def test_match_same_class_equals_a_plain_greedy_loop():
    rng = np.random.default_rng(4)
    for _ in range(300):
        D, G = rng.integers(0, 8, 2)
        iou = rng.choice([0.0, 0.3, 0.5, 0.7, 0.9], (D, G)) * rng.uniform(0.9, 1.1, (D, G))
        iou[rng.random((D, G)) < 0.2] = 0.5  # exact ties at the threshold
        scores = rng.choice([0.2, 0.5, 0.9], D)  # tied scores keep input order
        det_class, gt_class = rng.choice(["chair", "table"], D), rng.choice(["chair", "table"], G)
        np.testing.assert_array_equal(match_same_class(iou, scores, det_class, gt_class, 0.5),
                                      _greedy_loop(iou, scores, det_class, gt_class, 0.5))

"""No non-finite number is ever published: random finite K, D, P (extreme magnitudes included) through
the node's own steps — CameraInfo check, preparation (rectification), inference, marker fields.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings, strategies as st

from perspectivenet_core.data.bag_messages import BadInputError, camera_from_info
from perspectivenet_ros.markers import detection_fields
from perspectivenet_ros.params import DetectorParams
from perspectivenet_ros.pipeline import PreparedFrame, detect, prepare_rgb
from perspectivenet_ros.rectify import Rectifier
from perspectivenet_ros.testing import camera_info, header
from test_ros_detector import H, W, scene

PARAMS = DetectorParams(gravity_source="fixed", pitch_deg=5.0)
EXTREMES = [1e-300, 1e-50, 1e-6, 1e6, 1e20, 1e50, 1e300]
_WILD = st.one_of(st.sampled_from(EXTREMES + [-x for x in EXTREMES]),
                  st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False))
#: Focal lengths and principal point as factors of the image size: mostly physical, one time in five
#: extreme or negative (1e±300, 1e±50 …); always finite.
focal = st.one_of(*[st.floats(0.05, 20.0)] * 4, _WILD)
centre = st.one_of(*[st.floats(-0.5, 1.5)] * 4, _WILD)
coefficient = st.one_of(st.floats(-0.5, 0.5), st.sampled_from([0.0] * 3 + EXTREMES + [-x for x in EXTREMES]))
RGB = scene()
REACHED: list[int] = []  # detections of the examples that got through every check
SETTINGS = settings(max_examples=40, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def assert_all_finite(detections) -> None:
    for name in ("scores", "boxes2d", "points", "boxes3d", "corners_cam"):
        assert np.isfinite(getattr(detections, name)).all(), name
    fields = detection_fields(detections)
    for name, value in vars(fields).items():
        if isinstance(value, np.ndarray) and value.dtype.kind == "f":
            assert np.isfinite(value).all(), f"marker field {name}"


@SETTINGS
# Physical cameras that must pass every check and run through the model (the property's random draws lean
# to extremes, and which of them pass depends on Hypothesis's generation: in one suite order only 2 of 40 did).
@example(fx=1.0, fy=1.0, cx=0.5, cy=0.5, skew=0.0, D=[0.0] * 5, p_kind="K", p_scale=1.0)
@example(fx=0.8, fy=0.82, cx=0.45, cy=0.55, skew=0.0, D=[0.1, -0.05, 0.001, 0.0, 0.0], p_kind="K", p_scale=1.0)
@example(fx=1.4, fy=1.4, cx=0.52, cy=0.48, skew=0.0, D=[0.0] * 5, p_kind="scaled", p_scale=1.0)
@given(fx=focal, fy=focal, cx=centre, cy=centre, skew=coefficient, D=st.lists(coefficient, min_size=5, max_size=5),
       p_kind=st.sampled_from(["K", "zeros", "scaled", "last_row_zero"]), p_scale=focal)
def test_any_finite_camera_info_gives_finite_outputs_or_a_refusal(predictor, fx, fy, cx, cy, skew, D, p_kind,
                                                                  p_scale):
    K = np.array([[fx * W, skew * W, cx * W], [0.0, fy * W, cy * H], [0.0, 0.0, 1.0]])
    with np.errstate(over="ignore"):
        P = {"K": np.concatenate([K, np.zeros((3, 1))], 1), "zeros": np.zeros((3, 4)),
             "scaled": np.concatenate([K * [[p_scale], [p_scale], [1.0]], np.zeros((3, 1))], 1),
             "last_row_zero": np.concatenate([K[:2], np.zeros((1, 3))], 0) @ np.eye(3, 4)}[p_kind]
    P = np.nan_to_num(P, posinf=1e308, neginf=-1e308)  # finite, however extreme
    try:
        camera = camera_from_info(camera_info(K, W, H, header(0), D=D, P=P))
        frame = prepare_rgb(RGB, camera, None, PARAMS, Rectifier())
        detections, _ = detect(predictor, frame, PARAMS)
        REACHED.append(len(detections))
    except BadInputError as error:
        assert error.kind == "bad_camera_info", error
        assert "\n" not in str(error)
        return
    assert_all_finite(detections)


@pytest.mark.parametrize("f, c", [(1e20, 0.5), (1e50, 0.5), (1e300, 0.5), (110.0, 1e300)])
def test_detections_from_unchecked_extreme_intrinsics_are_dropped_not_published(predictor, f, c):
    """The last guard: K that no check stopped (the Predictor takes any positive finite one; 1e300 is inf
    in the model's float32, and its NaN boxes reached the markers before).
    """
    K = np.array([[f, 0.0, c * W], [0.0, f, c * H], [0.0, 0.0, 1.0]])
    raw = predictor.predict(RGB, K, pitch=0.087, roll=0.0)
    detections, dropped = detect(predictor, PreparedFrame(rgb=RGB, K=K, pitch=0.087, roll=0.0), PARAMS)
    assert_all_finite(detections)
    assert dropped == len(raw) - len(detections) == int(np.count_nonzero(~raw.finite()))
    if f == 1e300:
        assert len(raw) > 0 and dropped == len(raw)  # every box was NaN: none published


def test_the_property_reached_the_model():
    """Not vacuous: some random CameraInfos passed the checks and were run through the model."""
    if not REACHED:
        pytest.skip("run with test_any_finite_camera_info_gives_finite_outputs_or_a_refusal")
    assert len(REACHED) >= 4 and sum(REACHED) > 0, REACHED  # the 3 explicit examples and at least one random draw

"""The node's side of the Predictor: load it from the parameters, push the settings into it.

The node never touches tensors; everything model-related goes through
``perspectivenet_core.predictor.Predictor``.
"""
from __future__ import annotations

from pathlib import Path

from .params import DetectorParams, ParameterError


def resolve_device(device: str) -> str:
    """The core's rule (:func:`perspectivenet_core.device.resolve_device`); its errors as ParameterError."""
    from perspectivenet_core.device import resolve_device as core_resolve

    try:
        return str(core_resolve(device))
    except (RuntimeError, ValueError) as error:
        raise ParameterError(f"parameter 'device' = {device!r}: {error}") from error


def load_predictor(params: DetectorParams):
    """``Predictor.from_checkpoint(model_path or None, device)``; ParameterError naming the problem."""
    from perspectivenet_core.predictor import Predictor

    path = params.model_path or None
    device = resolve_device(params.device)
    try:
        return Predictor.from_checkpoint(path, device=device)
    except (OSError, ValueError) as error:  # CheckpointError is a ValueError
        where = repr(params.model_path) if path else "'' (the shipped default model)"
        raise ParameterError(f"parameter 'model_path' = {where}: cannot load the model: {error}") from error


def apply_settings(predictor, params: DetectorParams) -> None:
    """Score threshold, NMS IoU, max detections and input short side (0: keep the model's)."""
    predictor.score_threshold = params.score_threshold
    predictor.nms_iou = params.nms_iou
    predictor.max_detections = params.max_detections
    predictor.input_short_side = params.input_short_side or None


def check_class_filter(names: list[str], predictor) -> None:
    """``ParameterError`` if ``class_filter`` names a class the loaded model does not predict."""
    known = list(getattr(predictor, "class_names", []))
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ParameterError(f"parameter 'class_filter' names {unknown}, which the model does not predict "
                             f"(its classes: {', '.join(known)})")


def has_camera_head(predictor) -> bool:
    """Whether the loaded model estimates pitch/roll itself (``ModelConfig.camera_head``)."""
    return getattr(getattr(predictor, "model", None), "camera_head", None) is not None


def check_gravity_source(gravity_source: str, predictor) -> None:
    """``ParameterError`` if ``gravity_source`` is ``model`` and the loaded model has no camera head.

    Such a node would skip every frame; it is refused at start-up / configure / ``ros2 param set``.
    """
    if gravity_source == "model" and predictor is not None and not has_camera_head(predictor):
        raise ParameterError("parameter 'gravity_source' = 'model' but this model has no camera head (it cannot "
                             "estimate pitch/roll): use gravity_source:=imu (an Imu on 'imu') or gravity_source:=fixed "
                             "with pitch_deg/roll_deg, or a model trained with camera_head")


def ready_line(params: DetectorParams, predictor, topics: dict[str, str]) -> str:
    """The one line the node logs when it is ready: model, device, input size, gravity source, topics."""
    size = getattr(predictor, "input_short_side", None)
    gravity = params.gravity_source
    if gravity == "fixed":
        gravity += f" (pitch {params.pitch_deg:g} deg, roll {params.roll_deg:g} deg)"
    elif gravity == "model":
        gravity += " (the model's learned camera)"
    return (f"ready: model {model_label(params, predictor)}, device {getattr(predictor, 'device', params.device)}, "
            f"input short side {size} px, gravity {gravity}; "
            + ", ".join(f"{k} {v}" for k, v in topics.items()))


def model_label(params: DetectorParams, predictor) -> str:
    """What ``/diagnostics`` reports as the model: the checkpoint file name."""
    if params.model_path:
        return Path(params.model_path).name
    return "default" if predictor is None else str(getattr(predictor, "checkpoint_path", "default"))

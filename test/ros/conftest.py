"""Fixtures of the ROS tests: a tiny real checkpoint and Predictor, a fresh rclpy graph per test."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from perspectivenet_ros.testing import RosGraph

#: The SUN RGB-D sample photos shipped in the checkout (data/sunrgbd_samples/README.md).
REPO = Path(__file__).resolve().parents[2]
SUNRGBD_DIRS = (REPO / "data" / "sunrgbd_samples",)


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """One intra-op thread while a ROS test module runs (restored after it).

    The tests predict in the main thread and the node in its worker thread at once; with two
    threads each, on this 2-core machine, torch's thread pool made a 160×120 frame take
    seconds instead of ~80 ms (measured).
    """
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A randomly initialised ModelConfig.tiny() (with the camera head) saved as .safetensors."""
    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import save_checkpoint
    from perspectivenet_core.model.config import ModelConfig
    from perspectivenet_core.model.perspectivenet import build_model

    torch.manual_seed(0)
    config = ModelConfig.tiny(camera_head=True)
    model = build_model(config)
    path = tmp_path_factory.mktemp("model") / "tiny.safetensors"
    return save_checkpoint(path, model, config=config, class_names=list(CLASSES),
                           provenance={"purpose": "test/ros: random weights"})


@pytest.fixture(scope="session")
def predictor(tiny_checkpoint: Path):
    """The tiny model's Predictor with a zero score threshold, so every frame has detections."""
    from perspectivenet_core.predictor import Predictor

    return Predictor.from_checkpoint(tiny_checkpoint, score_threshold=0.0, max_detections=20)


@pytest.fixture
def graph():
    g = RosGraph()
    yield g
    g.close()


@pytest.fixture(scope="session")
def sunrgbd_dir() -> Path:
    for candidate in SUNRGBD_DIRS:
        if (candidate / "1" / "img.jpg").is_file():
            return candidate.resolve()
    pytest.skip(f"SUN RGB-D samples not found at {', '.join(map(str, SUNRGBD_DIRS))}")

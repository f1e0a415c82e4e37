"""tools/render_grid.py: the old-and-new renders picture of docs/results (issue 25) from two generated sets."""
import sys
from pathlib import Path

import cv2
import pytest

from perspectivenet_core.data.omni3d_json import write_dataset
from perspectivenet_core.data.synth import SynthConfig, generate_scene

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tools"))
import render_grid  # noqa: E402  tools/render_grid.py, a checkout tool


def _set(folder, seeds):
    records = [generate_scene(s, SynthConfig(size=(96, 72))) for s in seeds]
    write_dataset(folder, records)
    return folder


def test_grid_pairs_the_scenes_of_the_same_seed(tmp_path):
    a = _set(tmp_path / "a", [5, 6, 7])
    b = _set(tmp_path / "b", [6, 7, 8])
    out = tmp_path / "grid.jpg"
    assert render_grid.main(["--before", str(a), "--after", str(b), "--out", str(out), "--width", "80"]) == 0
    image = cv2.imread(str(out))
    assert image.shape == (2 * 60, 2 * 80, 3)  # the two shared seeds (6, 7), two tiles of 80x60 each
    # Seed 6's tiles are the same scene: they agree away from the label.
    assert abs(image[40:60, :80].astype(int) - image[40:60, 80:].astype(int)).mean() < 3
    with pytest.raises(ValueError, match="share no image id"):
        render_grid.grid(a, _set(tmp_path / "c", [9]), 4, 80, ("x", "y"))
    with pytest.raises(FileNotFoundError, match="no synthrooms.json"):
        render_grid.grid(tmp_path, b, 4, 80, ("x", "y"))

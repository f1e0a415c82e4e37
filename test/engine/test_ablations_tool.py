"""tools/ablations.py (make ablations) end to end at toy scale: real training runs of the rows from one
checkpoint, real evaluations, the seed pair, the table, the plot and the heatmap figure.
"""
import json
import sys
from pathlib import Path

import pytest

from perspectivenet_core.engine.cli import main as train_main

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))
import ablations  # noqa: E402


def test_rows_follow_the_protocol_and_differ_only_in_their_part(tmp_path):
    from perspectivenet_core.engine.config import TrainConfig

    init = tmp_path / "init.safetensors"
    full = TrainConfig.from_dict(ablations.row_config("full", 0, 600, init))
    assert full.max_iters == 600 and full.init_partial and full.init_from == str(init.resolve())
    assert full.model.camera_head and full.model.symmetry_aware  # the default stage's network
    for row, kind, _ in ablations.ROWS[1:]:
        cfg = TrainConfig.from_dict(ablations.row_config(kind, 0, 600, init))
        assert cfg.to_dict() | {"model": None} == full.to_dict() | {"model": None}, row  # same protocol
        changed = {k for k, v in cfg.model.to_dict().items() if v != full.model.to_dict()[k]}
        assert changed and changed <= {"pp_branch", "fusion", "use_pp_loss", "use_perspective_loss",
                                       "use_proj_loss"}, (row, changed)
    seeded = TrainConfig.from_dict(ablations.row_config("S2", 1, 600, init))
    assert seeded.seed == 1 and seeded.model == TrainConfig.from_dict(ablations.row_config("S2", 0, 600, init)).model
    assert ablations.closest_row({"full": {"mAP": 30.0}, "S1": {"mAP": 20.0}, "S2": {"mAP": 31.0}}) == "S2"


@pytest.mark.slow
def test_make_ablations_at_toy_scale(synth_json, tmp_path, capsys):
    cache = tmp_path / "cache"
    for split in ("train", "test"):  # the tool's data: the recipe's split folders
        (cache / "synthrooms" / split).mkdir(parents=True)
        (cache / "synthrooms" / split / "synthrooms.json").symlink_to(synth_json)
        for image in synth_json.parent.iterdir():
            if image != synth_json:
                (cache / "synthrooms" / split / image.name).symlink_to(image)
    protocol = tmp_path / "protocol.yaml"
    protocol.write_text("preset: tiny\nconsistency_from: 0\nmodel:\n  camera_head: true\n")
    assert train_main(["--data", str(synth_json), "--config", str(protocol), "--iters", "1", "--device", "cpu",
                       "--no-progress", "--out", str(tmp_path / "init")]) == 0
    out = tmp_path / "results"
    args = ["--cache", str(cache), "--init", str(tmp_path / "init" / "model.safetensors"), "--iters", "1",
            "--config", str(protocol), "--rows", "S1,heatmap", "--out", str(out)]
    assert ablations.main(args) == 0
    summary = json.loads((out / "ablations.json").read_text())
    assert set(summary["rows"]) == {"full", "S1", "heatmap"}
    assert summary["seed_pair"][0] == "full" and summary["seed_pair"][1] in ("S1", "heatmap")
    assert all(len(summary["seeds"][r]) == 2 for r in summary["seed_pair"])
    table = (out / "ablations.md").read_text()
    assert "| S1 |" in table and "35.23" in table and "| heatmap |" in table  # the paper's S1 beside ours
    shared = summary["pp_px_shared_objects"]  # §4.4: both branches on the GT objects both detect
    assert shared["objects"] >= 0 and set(shared) == {"objects", "full", "heatmap"}
    for name in ("ablations.png", "heatmap_vs_template.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    s1 = json.loads((cache / "ablations" / "S1" / "config.json").read_text())
    assert s1["model"]["pp_branch"] == "none" and s1["model"]["use_proj_loss"] and s1["init_partial"]
    # A rerun trains and evaluates nothing: every run is finished.
    capsys.readouterr()
    assert ablations.main(args) == 0
    assert "engine.cli" not in capsys.readouterr().out


def test_missing_data_or_init_is_one_error_line(tmp_path, capsys):
    assert ablations.main(["--cache", str(tmp_path), "--init", str(tmp_path / "none.safetensors")]) == 2
    assert "synthrooms.json does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        ablations.main(["--cache", str(tmp_path), "--rows", "S9"])
    assert "unknown ['S9']" in capsys.readouterr().err


def test_matched_points_pairs_by_class_iou_and_score():
    import numpy as np

    from perspectivenet_core.data.records import ImageRecord, ObjectRecord
    from perspectivenet_core.evaluation.predictions import ImagePredictions

    def obj(category, box, ignore=False):
        return ObjectRecord(category=category, box2d=np.array(box, float), box3d=np.zeros(7),
                            points=np.zeros((9, 2)), ignore=ignore)

    rec = ImageRecord(image_id=7, width=100, height=100, K=np.eye(3), pitch=0.0, roll=0.0,
                      objects=[obj("chair", [0, 0, 10, 10]), obj("table", [50, 50, 90, 90]),
                               obj("chair", [20, 20, 30, 30], ignore=True)])
    points = np.arange(4 * 18, dtype=float).reshape(4, 9, 2)
    pred = ImagePredictions(7, ["chair", "chair", "bed", "chair"], np.array([0.9, 0.95, 0.99, 0.8]),
                            np.array([[0, 0, 10, 10], [1, 1, 10, 10], [50, 50, 90, 90], [20, 20, 30, 30]], float),
                            np.zeros((4, 7)), points, np.zeros(4))
    matched = ablations.matched_points([rec], {7: pred})
    # The higher-scoring chair takes the chair; the bed is the wrong class for the table; the ignored
    # chair is not a target.
    assert list(matched) == [(7, 0)]
    np.testing.assert_array_equal(matched[(7, 0)], points[1])

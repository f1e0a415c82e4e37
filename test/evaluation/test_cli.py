"""perspectivenet-eval end to end on real files: GT written with omni3d_json, predictions JSON, outputs."""
import json

import numpy as np
import pytest
from perspectivenet_core.evaluation.testing import dets_from_gt, random_scene

from perspectivenet_core.data.omni3d_json import read_dataset, write_dataset
from perspectivenet_core.evaluation.cli import main
from perspectivenet_core.evaluation.predictions import write_predictions

#: Reference values (by hand, Monte-Carlo): `make test-kernels` reruns them under other kernels.
pytestmark = pytest.mark.numerics


@pytest.fixture(scope="module")
def gt_json(tmp_path_factory):
    rng = np.random.default_rng(0)
    records = [random_scene(rng, i, 6, classes=("bed", "chair", "sofa", "table", "lamp", "garbage_bin"))
               for i in range(12)]
    for rec in records:
        rec.width, rec.height = 640, 480
        rec.image = np.zeros((rec.height, rec.width, 3), dtype=np.uint8)
    return write_dataset(tmp_path_factory.mktemp("gt"), records, name="gt")


def _write_preds(path, gt, noise, seed=1):
    rng = np.random.default_rng(seed)
    dets = [dets_from_gt(rec, rng, noise=noise) for rec in gt]
    write_predictions(path, [r.image_id for r in gt], dets)
    records = json.loads(path.read_text())
    rng.shuffle(records)  # order of the file does not matter
    path.write_text(json.dumps(records))
    return path


def test_shuffled_ground_truth_gives_ap_one(tmp_path, gt_json, capsys):
    gt = read_dataset(gt_json)
    pred = _write_preds(tmp_path / "pred.json", gt, noise=0.0)
    assert main(["--gt", str(gt_json), "--pred", str(pred), "--out", str(tmp_path / "out")]) == 0
    assert "mAP" in capsys.readouterr().out
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["ap3d@0.15"]["mAP"] == pytest.approx(1.0)
    assert report["omni3d"]["summary"]["AP3D"] == pytest.approx(1.0)
    assert report["ap2d@0.5"]["mAP"] == pytest.approx(1.0)
    assert report["errors"]["match_2d@0.5"]["pp_px"]["mean"] == pytest.approx(0.0, abs=1e-6)
    assert set(report["ap3d@0.15"]["per_class"]) == {"bed", "chair", "sofa", "table", "lamp", "bin"}
    md = (tmp_path / "out" / "report.md").read_text()
    assert "| bed | chair | sofa | table | desk | toilet | bin | sink | shelf | lamp | mAP |" in md
    assert "| pred | 100.00 | 100.00 | 100.00 | 100.00 | — | — | 100.00 | — | — | 100.00 | 100.00 |" in md
    assert "Ignored ground truth" in md
    for png in ("pr_curves.png", "pp_error_hist.png"):
        assert (tmp_path / "out" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_ap_falls_as_the_perturbation_grows(tmp_path, gt_json):
    gt = read_dataset(gt_json)
    maps, pp = [], []
    for k, noise in enumerate((0.03, 0.15, 0.4)):
        pred = _write_preds(tmp_path / f"pred{k}.json", gt, noise=noise)
        out = tmp_path / f"out{k}"
        assert main(["--gt", str(gt_json), "--pred", str(pred), "--out", str(out), "--no-plots"]) == 0
        report = json.loads((out / "report.json").read_text())
        maps.append(report["ap3d@0.25"]["mAP"])
        pp.append(report["errors"]["match_2d@0.5"]["pp_px"]["mean"])
    assert maps[0] > maps[1] > maps[2], maps
    assert pp[0] < pp[1], pp


def test_errors_are_one_line(tmp_path, gt_json, capsys):
    gt = read_dataset(gt_json)
    pred = _write_preds(tmp_path / "pred.json", gt, noise=0.0)
    records = json.loads(pred.read_text())
    del records[4]["dimensions"], records[4]["box3d_level"]
    pred.write_text(json.dumps(records))
    assert main(["--gt", str(gt_json), "--pred", str(pred), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "pred.json: record 4 (image_id" in err and "'dimensions' is missing" in err
    assert main(["--gt", str(tmp_path / "nope.json"), "--pred", str(pred), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nope.json" in err


def test_checkpoint_mode_runs_the_predictor(tmp_path):
    pytest.importorskip("perspectivenet_core.predictor")
    import torch

    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import save_checkpoint
    from perspectivenet_core.model.config import ModelConfig
    from perspectivenet_core.model.perspectivenet import build_model

    rng = np.random.default_rng(3)
    records = [random_scene(rng, 0, 3)]
    for rec in records:  # small images: the tiny model runs at 128 px anyway
        rec.width, rec.height, rec.K = 160, 120, rec.K * [[0.25], [0.25], [1]]
        rec.image = rng.integers(0, 255, (rec.height, rec.width, 3), dtype=np.uint8)
    gt_json = write_dataset(tmp_path / "gt", records, name="gt")
    torch.manual_seed(0)
    cfg = ModelConfig.tiny()
    ckpt = save_checkpoint(tmp_path / "tiny.safetensors", build_model(cfg), config=cfg, class_names=list(CLASSES),
                           provenance={"test": "evaluation cli"})
    out = tmp_path / "out"
    assert main(["--gt", str(gt_json), "--checkpoint", str(ckpt), "--out", str(out), "--no-plots"]) == 0
    report = json.loads((out / "report.json").read_text())
    written = json.loads((out / "predictions.json").read_text())
    assert report["counts"]["predictions"] == len(written)
    assert report["meta"]["gravity"] == "gt"
    assert report["ap3d@0.15"]["mAP"] is not None  # defined (an untrained model scores near 0)

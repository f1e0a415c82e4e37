"""Exact resume: N steps in one go == N/2 steps, stop, new process state, resume for N/2."""
import json

import pytest
import torch

from perspectivenet_core.checkpoint import load_checkpoint
from perspectivenet_core.engine.cli import build_trainer
from perspectivenet_core.engine.config import TrainConfig
from perspectivenet_core.engine.trainer import LOG_FILE

CPU = torch.device("cpu")


def _cfg(**kw):
    # Augmentation on, an epoch boundary inside a batch (3 images, batch 2), and the consistency
    # losses switching on at step 3 (second lr step), i.e. after the resume point.
    base = dict(max_iters=4, lr_steps=[1, 3], checkpoint_every=2, batch_size=2, flip_prob=0.5, box_jitter=0.1,
                lr=0.01, warmup_iters=2, seed=3)
    base.update(kw)
    return TrainConfig.from_dict(base, base=TrainConfig.tiny())


def _log(run):
    return [json.loads(line) for line in (run / LOG_FILE).read_text().splitlines()]


def test_resume_equals_uninterrupted(synth_json, tmp_path):
    cfg = _cfg()
    straight = build_trainer(cfg, synth_json, tmp_path / "a", device=CPU, progress=False).train()
    assert straight.start_iter == 0 and [r["iter"] for r in straight.losses] == [1, 2, 3, 4]
    assert "loss_proj" not in straight.losses[2] and "loss_proj" in straight.losses[3]

    first = build_trainer(cfg, synth_json, tmp_path / "b", device=CPU, progress=False).train(until=2)
    assert first.final_checkpoint is None and not (tmp_path / "b" / "model.safetensors").exists()
    # A crash after logging step 3 but before its checkpoint: the resumed run must drop that line.
    with (tmp_path / "b" / LOG_FILE).open("a") as f:
        f.write(json.dumps({"iter": 3, "lr": 0.0, "loss": -1.0}) + "\n")
    torch.manual_seed(12345)  # a different process RNG: resume must restore / not depend on it
    torch.rand(17)
    second = build_trainer(cfg, synth_json, tmp_path / "b", device=CPU, progress=False).train()
    assert second.start_iter == 2 and second.final_checkpoint is not None

    resumed = first.losses + second.losses
    assert [r["iter"] for r in resumed] == [1, 2, 3, 4]
    for a, b in zip(straight.losses, resumed):
        assert a["image_ids"] == b["image_ids"]
        assert {k for k in a if k.startswith("loss")} == {k for k in b if k.startswith("loss")}
        for k in a:
            if k.startswith("loss"):
                assert b[k] == pytest.approx(a[k], rel=1e-6, abs=1e-7), (a["iter"], k)
    assert [r["loss"] for r in _log(tmp_path / "b")] == pytest.approx([r["loss"] for r in straight.losses])

    wa, meta_a = load_checkpoint(tmp_path / "a" / "model.safetensors")
    wb, meta_b = load_checkpoint(tmp_path / "b" / "model.safetensors")
    for k in wa:
        torch.testing.assert_close(wb[k], wa[k], rtol=0, atol=1e-6, msg=k)
    assert meta_a.provenance["iterations"] == meta_b.provenance["iterations"] == 4
    assert meta_b.provenance["data"].endswith("synthrooms.json")
    # The data order really is shuffled and crosses epochs: 3 images, 4 steps of 2.
    ids = [i for r in straight.losses for i in r["image_ids"]]
    assert sorted(ids[:3]) == [0, 1, 2] and sorted(ids[3:6]) == [0, 1, 2]

    # Finished: running again trains nothing and keeps the final model.
    before = (tmp_path / "b" / "model.safetensors").read_bytes()
    again = build_trainer(cfg, synth_json, tmp_path / "b", device=CPU, progress=False).train()
    assert again.start_iter == 4 and again.losses == []
    assert (tmp_path / "b" / "model.safetensors").read_bytes() == before

    # Another config on the same folder is refused, naming what differs.
    with pytest.raises(ValueError, match=r"different config.*\['lr'\]"):
        build_trainer(_cfg(lr=0.02), synth_json, tmp_path / "b", device=CPU, progress=False).train()


def test_a_run_of_an_older_version_resumes(synth_json, tmp_path, capsys):
    """A run folder whose stored config predates a field (init_partial) or a rename resumes.

    The rename: use_consistency_loss, now two switches; the stored old switch is honoured, not
    replaced by today's default.
    """
    from perspectivenet_core.engine.cli import main
    from perspectivenet_core.engine.config import TrainConfig
    from perspectivenet_core.engine.state import load_state, save_state

    run = tmp_path / "old"
    common = ["--data", str(synth_json), "--device", "cpu", "--no-progress", "--out", str(run)]
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("preset: tiny\nmax_iters: 2\nlr_steps: []\nmodel:\n  use_perspective_loss: false\n"
                   "  use_proj_loss: false\n")
    assert main(common + ["--config", str(cfg), "--until", "1"]) == 0
    state_path = run / "train_state.safetensors"
    state = load_state(state_path)
    old = dict(state["train_config"])
    del old["init_partial"]
    model = {k: v for k, v in old["model"].items() if k not in ("use_perspective_loss", "use_proj_loss")}
    old["model"] = {**model, "use_consistency_loss": False}
    save_state(state_path, {**state, "train_config": old})
    config = json.loads((run / "config.json").read_text())
    del config["init_partial"]
    config["model"] = dict(old["model"])
    (run / "config.json").write_text(json.dumps(config))
    capsys.readouterr()
    assert main(common) == 0
    assert "resumed at iteration 1, finished 2" in capsys.readouterr().err
    restored = TrainConfig.from_dict(old)
    assert not restored.model.use_perspective_loss and not restored.model.use_proj_loss and not restored.init_partial

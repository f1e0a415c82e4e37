"""The default model's recipe (make train-default): split layout, dry run, skipping, resumable steps.

The dry-run tests run in a second. The whole recipe at toy scale (``--tiny``: real
SynthRooms generation, 2 training iterations, both evaluations, publication) takes about a
minute on a loaded 2-core machine, so it runs only with ``PN_RECIPE_TINY=1``:

    PN_RECIPE_TINY=1 .venv/bin/python -m pytest test/engine/test_recipe.py -q
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import recipe  # noqa: E402  tools/recipe.py, a checkout tool
from recipe import EVALS, SPLITS, Recipe, main  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def test_splits_are_the_agreed_folders_seeds_and_sizes():
    assert [(s.name, s.seed, s.num, s.size) for s in SPLITS] == [
        ("train", 0, 5000, (640, 480)), ("val", 1_000_000, 200, (640, 480)),
        ("test", 2_000_000, 200, (640, 480)), ("test_730x530", 2_100_000, 100, (730, 530))]
    ranges = [range(s.seed, s.seed + s.num) for s in SPLITS]
    assert all(set(a).isdisjoint(b) for i, a in enumerate(ranges) for b in ranges[i + 1:])
    assert [(e.split, e.gravity) for e in EVALS] == [("test", "gt"), ("test", "model"), ("test_730x530", "gt")]
    assert len({e.folder for e in EVALS}) == len({e.published for e in EVALS}) == len(EVALS)


#: Two stages, the second started from the first (the machinery the recipe keeps for longer schedules).
TWO_STAGES = (recipe.Stage("default", recipe.DEFAULT_CONFIG),
              recipe.Stage("default_ft", recipe.FINETUNE_CONFIG, init_from="default"))


def test_the_renders_comparison_is_the_frozen_recipe_at_4000_steps():
    """config/renders_ab.yaml (docs/results.md, old renders against new) is the shipped run's setup.

    The network and optimiser are the shipped run's, the schedule shortened in proportion, so the
    comparison speaks for the recipe.
    """
    import dataclasses

    from perspectivenet_core.engine.config import load_train_config

    ab, frozen = load_train_config(REPO / "config" / "renders_ab.yaml"), load_train_config(recipe.FROZEN_CONFIG)
    assert ab.model == frozen.model
    assert ab.max_iters == 4000
    for a, f in zip(ab.lr_steps, frozen.lr_steps, strict=True):
        assert a / ab.max_iters == pytest.approx(f / frozen.max_iters, abs=0.01)
    assert ab.consistency_iter / ab.max_iters == pytest.approx(frozen.consistency_iter / frozen.max_iters)
    schedule = {"max_iters", "lr_steps", "consistency_iter", "consistency_from", "eval_every"}
    for field in dataclasses.fields(frozen):
        if field.name not in schedule:
            assert getattr(ab, field.name) == getattr(frozen, field.name), field.name


def test_committed_configs_load_and_fine_tuning_fits_the_default_network(tmp_path):
    import dataclasses

    from perspectivenet_core.checkpoint import read_metadata
    from perspectivenet_core.engine.config import load_train_config
    from perspectivenet_core.model.config import ModelConfig

    assert recipe.DEFAULT_CONFIG == REPO / "config" / "train_default.yaml"
    assert [(s.name, s.config, s.init_from) for s in recipe.STAGES] == [("default", recipe.FROZEN_CONFIG, None)]
    assert [(s.name, s.config, s.init_from) for s in recipe.PREVIOUS_STAGES] == [
        ("compact", recipe.COMPACT_CONFIG, None), ("compact_ft", recipe.COMPACT_FT_CONFIG, "compact"),
        ("default", recipe.DEFAULT_CONFIG, "compact_ft")]
    frozen, compact, compact_ft, default, finetune = (load_train_config(p) for p in (
        recipe.FROZEN_CONFIG, recipe.COMPACT_CONFIG, recipe.COMPACT_FT_CONFIG, recipe.DEFAULT_CONFIG,
        recipe.FINETUNE_CONFIG))
    # The shipped model's run: the frozen ImageNet Lite0 from the feature cache, with the camera head.
    assert frozen.model.frozen_trunk and frozen.model.backbone == "efficientnet_lite0"
    assert frozen.model.backbone_weights == "imagenet" and frozen.feature_cache == "auto"
    assert frozen.model.camera_head and frozen.model.symmetry_aware and frozen.model.num_classes == 30
    assert frozen.photometric == 0  # cached features: the variation is in the renders
    assert 0 < frozen.consistency_iter < frozen.lr_steps[0] < frozen.max_iters  # consistency over a real share
    # The previous recipe: one network through the stages; the last adds the camera head (and symmetry-aware
    # targets, a loss switch), which --init-from allows.
    assert default.max_iters > 0 and default.model.camera_head and default.photometric > 0
    assert compact.model == compact_ft.model == dataclasses.replace(default.model, camera_head=False,
                                                                    symmetry_aware=False)
    shipped = ModelConfig.from_dict(read_metadata(recipe.DEFAULT_MODEL_OUT).config)
    assert finetune.model == shipped == frozen.model  # --init-from of the shipped model needs its tensors
    assert finetune.feature_cache is None and finetune.photometric > 0  # user data: any image sizes, from images
    lite = load_train_config(recipe.LITE_CONFIG)
    assert lite.model.backbone == "efficientnet_lite0" and lite.model.symmetry_aware and lite.model.camera_head
    assert 0 < lite.consistency_iter < lite.lr_steps[0]
    for path in sorted((REPO / "config" / "short_runs").glob("[bc]_*.yaml")):  # the comparison's rows
        assert load_train_config(path).max_iters == lite.max_iters  # --iters scales them alike
    for path in sorted((REPO / "config" / "short_runs").glob("ft_*.yaml")):  # the diagnostic pair
        assert load_train_config(path).model == lite.model
    alternative = load_train_config(REPO / "config" / "short_runs" / "camera_lr3e-4.yaml")  # model-selection.md
    assert alternative.lr == 3e-4 and dataclasses.replace(alternative, lr=default.lr) == default


def test_cache_default_follows_pn_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("PN_CACHE", str(tmp_path))
    assert recipe.default_cache() == tmp_path
    monkeypatch.delenv("PN_CACHE")
    assert recipe.default_cache() == Path.home() / ".cache" / "perspectivenet"


def test_dry_run_prints_every_command_and_writes_nothing(tmp_path, capsys):
    model_out, results_out = tmp_path / "pub" / "default.safetensors", tmp_path / "pub" / "results"
    assert main(["--cache", str(tmp_path / "cache"), "--dry-run", "--device", "cpu", "--model-out", str(model_out),
                 "--results-out", str(results_out)]) == 0
    out = capsys.readouterr().out
    assert not (tmp_path / "cache").exists() and not (tmp_path / "pub").exists()
    for split in SPLITS:
        assert f"--seed {split.seed}" in out and "--size {}x{}".format(*split.size) in out
        assert str(tmp_path / "cache" / "synthrooms" / f".{split.name}.tmp") in out
    runs = tmp_path / "cache" / "runs"
    run = runs / "default"
    for stage in recipe.STAGES:
        assert f"--config {stage.config} --data " in out and f"--out {runs / stage.name} --device cpu" in out
    assert f"--out {runs / 'default'} --device cpu --no-progress\n" in out and "--init-from" not in out
    assert f"--gt {tmp_path / 'cache' / 'synthrooms' / 'val' / 'synthrooms.json'} --checkpoint " \
           f"{run / 'model.safetensors'} --out {run / 'eval_val'}" in out
    for ev in EVALS:
        assert f"--checkpoint {run / 'model.safetensors'} --out {run / ev.folder}" in out
    assert "--gravity model" in out and "--gravity gt" in out
    assert f"{run / 'model.safetensors'} -> {model_out}" in out
    assert f"-> {results_out / 'test' / 'report.json'}" in out and "predictions.json" not in out


def test_existing_splits_are_kept_and_a_finished_run_is_not_retrained(tmp_path, capsys):
    cache = tmp_path / "cache"
    for split in SPLITS:
        (cache / "synthrooms" / split.name).mkdir(parents=True)
        (cache / "synthrooms" / split.name / "synthrooms.json").write_text("{}")
    (cache / "runs" / "default").mkdir(parents=True)
    (cache / "runs" / "default" / "model.safetensors").write_bytes(b"")
    Recipe(cache, dry_run=True, stages=TWO_STAGES).run(("data", "train"))
    out = capsys.readouterr().out
    assert out.count("exists; kept") == len(SPLITS) and "synth.cli" not in out
    assert "the default stage is finished" in out  # the first stage is not retrained ...
    assert out.count("engine.cli") == 1 and "--init-from" in out  # ... the second one starts from it
    (cache / "runs" / "default_ft").mkdir(parents=True)
    (cache / "runs" / "default_ft" / "model.safetensors").write_bytes(b"")
    Recipe(cache, dry_run=True, stages=TWO_STAGES).run(("train",))
    out = capsys.readouterr().out
    assert "the default_ft stage is finished" in out and "engine.cli" not in out


@pytest.mark.parametrize("val_maps, chosen", [((0.30, 0.25), "default"), ((0.20, 0.25), "default_ft"),
                                              ((0.25, 0.25), "default_ft")])
def test_the_best_validation_map_is_selected_tested_and_published(tmp_path, monkeypatch, capsys, val_maps, chosen):
    """Selection logic only: the evaluation CLI is replaced by a writer of its report.json (the real
    evaluation runs in test_tiny_recipe_end_to_end_and_rerun).
    """
    cache = tmp_path / "cache"
    for stage in TWO_STAGES:
        (cache / "runs" / stage.name).mkdir(parents=True)
        (cache / "runs" / stage.name / "model.safetensors").write_bytes(b"")
    evaluated = []

    def fake_evaluate(self, model, split, out, method, gravity="gt"):
        evaluated.append((model.parent.name, split, gravity))
        value = val_maps[[st.name for st in TWO_STAGES].index(model.parent.name)]
        out.mkdir(parents=True, exist_ok=True)
        (out / "report.json").write_text(json.dumps({"main": {"mAP": value, "mAP_all": value / 2}}))

    monkeypatch.setattr(Recipe, "_evaluate", fake_evaluate)
    monkeypatch.setattr(recipe, "_has_camera_head", lambda path: True)  # the placeholder files hold no header
    rec = Recipe(cache, stages=TWO_STAGES)
    rec.eval()
    assert evaluated == [("default", "val", "gt"), ("default_ft", "val", "gt"), (chosen, "test", "gt"),
                         (chosen, "test", "model"), (chosen, "test_730x530", "gt")]
    selection = json.loads((cache / "runs" / "selected.json").read_text())
    assert selection["selected"] == chosen and selection["val"]["default"]["mAP"] == val_maps[0]
    assert rec.selected_stage().name == chosen
    assert f"selected the {chosen} stage" in capsys.readouterr().out


def test_publish_needs_a_selection(tmp_path, capsys):
    assert main(["--cache", str(tmp_path), "--steps", "publish", "--model-out", str(tmp_path / "m.safetensors"),
                 "--results-out", str(tmp_path / "r")]) == 2
    assert "no model selection yet" in capsys.readouterr().err


def test_a_split_folder_without_its_json_is_refused(tmp_path):
    (tmp_path / "synthrooms" / "test").mkdir(parents=True)
    rec = Recipe(tmp_path, splits=tuple(s for s in SPLITS if s.name == "test"))
    with pytest.raises(RuntimeError, match="exists without synthrooms.json"):
        rec.data()


def test_bad_step_and_missing_model_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--steps", "data,fly"])
    assert "unknown step" in capsys.readouterr().err
    assert main(["--cache", str(tmp_path), "--steps", "eval"]) == 2
    assert "no final model yet" in capsys.readouterr().err


@pytest.mark.slow
def test_tiny_recipe_end_to_end_and_rerun(tmp_path, capsys):
    cache, pub = tmp_path / "cache", tmp_path / "pub"
    argv = ["--tiny", "--cache", str(cache), "--device", "cpu", "--model-out", str(pub / "default.safetensors"),
            "--results-out", str(pub / "results")]
    assert main(argv) == 0
    for split in SPLITS:
        data = json.loads((cache / "synthrooms" / split.name / "synthrooms.json").read_text())
        assert data["images"][0]["id"] == split.seed
        assert not (cache / "synthrooms" / f".{split.name}.tmp").exists()
    assert json.loads(
        (cache / "synthrooms" / "test_730x530" / "synthrooms.json").read_text())["images"][0]["width"] == 146
    from perspectivenet_core.checkpoint import load_checkpoint, read_metadata

    load_checkpoint(pub / "default.safetensors")
    for split in ("val",) + tuple(e.published for e in EVALS if e.gravity == "gt"):  # tiny: no camera head
        assert "main" in json.loads((pub / "results" / split / "report.json").read_text())
    assert json.loads((pub / "results" / "selected.json").read_text())["selected"] in ("default", "default_ft")
    assert (pub / "results" / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    times = json.loads((cache / "runs" / "recipe_times.json").read_text())  # what "from nothing" cost
    assert set(times) == {"data", "train", "eval", "publish"} and times["data"]["runs"] == 1
    assert times["data"]["wall_s"] > 0 and times["train"]["cpu_s"] > 0  # the commands' CPU, not the recipe's
    assert json.loads((pub / "results" / "recipe_times.json").read_text())["train"] == times["train"]
    capsys.readouterr()
    assert main(argv) == 0  # rerun: data kept, training already at its end
    assert capsys.readouterr().out.count("exists; kept") == len(SPLITS)
    rerun = json.loads((cache / "runs" / "recipe_times.json").read_text())
    assert rerun["data"]["runs"] == 2 and rerun["data"]["wall_s"] >= times["data"]["wall_s"]  # summed
    from perspectivenet_core.engine.config import TrainConfig

    second = TrainConfig.from_dict(json.loads((cache / "runs" / "default_ft" / "config.json").read_text()))
    assert second.init_from == str((cache / "runs" / "default" / "model.safetensors").resolve())
    assert read_metadata(pub / "default.safetensors").provenance["shipped_export"]["from"] == str(
        cache / "runs" / "default_ft" / "model.safetensors")


def test_shipped_export_halves_the_parameters_and_loads_back(tmp_path, capsys):
    import torch

    from perspectivenet_core.categories import CLASSES
    from perspectivenet_core.checkpoint import load_checkpoint, load_model, save_checkpoint
    from perspectivenet_core.model.config import ModelConfig
    from perspectivenet_core.model.perspectivenet import build_model

    torch.manual_seed(0)
    cfg = ModelConfig.tiny()
    model = build_model(cfg)
    src = save_checkpoint(tmp_path / "run.safetensors", model, config=cfg, class_names=CLASSES,
                          provenance={"iterations": 7})
    dst = tmp_path / "models" / "default.safetensors"
    assert main(["--ship", str(src), "--model-out", str(dst)]) == 0
    assert "float16" in capsys.readouterr().out
    assert dst.stat().st_size < 0.55 * src.stat().st_size
    state, meta = load_checkpoint(dst)
    assert meta.provenance["iterations"] == 7 and meta.provenance["shipped_export"]["parameters_dtype"] == "float16"
    loaded, _ = load_model(dst)
    params = dict(model.named_parameters())
    for name, value in loaded.state_dict().items():
        assert value.dtype == model.state_dict()[name].dtype  # the model stays float32
        expected = params[name].detach().half().float() if name in params else model.state_dict()[name]
        assert torch.equal(value, expected), name
    assert main(["--ship", str(tmp_path / "missing.safetensors"), "--model-out", str(dst)]) == 2
    assert "missing.safetensors" in capsys.readouterr().err


def test_the_shipped_model_starts_a_fine_tuning_run_of_the_finetune_config(synth_json, tmp_path):
    """docs/training.md: --init-from perspectivenet_core/models/default.safetensors with the stage-2 config."""
    import dataclasses

    import torch

    from perspectivenet_core.checkpoint import load_checkpoint
    from perspectivenet_core.engine.cli import build_trainer
    from perspectivenet_core.engine.config import load_train_config

    cfg = dataclasses.replace(load_train_config(recipe.FINETUNE_CONFIG), init_from=str(recipe.DEFAULT_MODEL_OUT))
    trainer = build_trainer(cfg, synth_json, tmp_path / "run", device=torch.device("cpu"), progress=False)
    own_sizes = trainer.model.class_mean_sizes.clone()
    trainer.init_weights(cfg.init_from)
    shipped, _ = load_checkpoint(recipe.DEFAULT_MODEL_OUT)
    state = trainer.model.state_dict()
    assert all(torch.equal(state[k], shipped[k].to(state[k].dtype)) for k in shipped if k != "class_mean_sizes")
    assert state["class_mean_sizes"].dtype == torch.float32
    assert torch.equal(state["class_mean_sizes"], own_sizes)  # the new data's sizes, not the checkpoint's
    assert not torch.equal(own_sizes, shipped["class_mean_sizes"].float())

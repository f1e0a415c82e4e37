"""PerspectiveNet end to end on the tiny config: outputs, gradients, ablations, invariances."""
import pytest
import torch
import torch.nn.functional as F

from perspectivenet_core.geometry import scale_intrinsics, scale_points
from perspectivenet_core.model import ModelConfig, ablation, build_model
from perspectivenet_core.model.heads import Fusion

from model_scenes import camera_of, make_target

REGRESSION_KEYS = ("loss_box2d", "loss_dis", "loss_ori", "loss_size", "loss_box3d", "loss_pp", "loss_d1",
                   "loss_d2", "loss_grav", "loss_proj")


def _train_losses(model, images, targets):
    model.train()
    model.set_consistency_losses(True)
    return model(images, targets)


def _eval(model, images, cameras):
    model.eval()
    model.roi_heads.score_thresh = 0.0  # a random model's scores are ~1/31
    with torch.no_grad():
        return model(images, cameras=cameras)


def test_train_and_eval_outputs(images):
    model = build_model(ModelConfig.tiny())
    targets = [make_target(), make_target(pitch=-0.1, roll=0.0)]
    losses = _train_losses(model, images, targets)
    expected = {"loss_objectness", "loss_rpn_box_reg", "loss_cls", *REGRESSION_KEYS}
    assert set(losses) == expected
    assert all(v.shape == () and v.dtype == torch.float32 and torch.isfinite(v) for v in losses.values())
    model.set_consistency_losses(False)
    assert not {"loss_d1", "loss_d2", "loss_grav", "loss_proj"} & set(model(images, targets))

    out = _eval(model, images, [camera_of(t) for t in targets])
    assert len(out) == 2
    for det, t in zip(out, targets):
        n = len(det["boxes"])
        assert n > 0
        shapes = {"boxes": (n, 4), "labels": (n,), "scores": (n,), "points": (n, 9, 2), "boxes3d": (n, 7),
                  "pitch": (), "roll": ()}
        assert {k: tuple(v.shape) for k, v in det.items()} == shapes
        assert det["labels"].dtype == torch.int64 and 1 <= det["labels"].min() and det["labels"].max() <= 30
        assert all(det[k].dtype == torch.float32 for k in shapes if k != "labels")
        assert det["pitch"] == t["pitch"] and det["roll"] == t["roll"]
        assert (det["boxes3d"][:, 3:6] > 0).all()


def test_camera_head_used_when_pitch_roll_missing(images):
    model = build_model(ModelConfig.tiny(camera_head=True))
    targets = [make_target(), make_target()]
    losses = _train_losses(model, images, targets)
    assert {"loss_cam_pitch", "loss_cam_roll"} <= set(losses)
    learned = _eval(model, images, [camera_of(t, given=False) for t in targets])
    given = _eval(model, images, [camera_of(targets[0]), camera_of(targets[1], given=False)])
    cfg = ModelConfig.tiny()
    for det in learned:
        assert cfg.pitch_range[0] - 0.2 < det["pitch"] < cfg.pitch_range[1] + 0.2
        assert det["points"].shape[1:] == (9, 2)
    assert given[0]["pitch"] == targets[0]["pitch"] and given[1]["pitch"] == learned[1]["pitch"]
    torch.testing.assert_close(given[1]["boxes3d"], learned[1]["boxes3d"])

    plain = build_model(ModelConfig.tiny())
    with pytest.raises(ValueError, match="camera head"):
        _eval(plain, images, [camera_of(t, given=False) for t in targets])


BRANCHES = {
    "2D": ("roi_heads.box_predictor.cls_score", "roi_heads.box_predictor.bbox_pred", "roi_heads.box_head.fc6"),
    "perspective": ("roi_heads.pp_predictor.templates", "roi_heads.pp_predictor.coefficients", "roi_heads.pp_head.fc6"),
    "3D": ("roi_heads.box3d_predictor.fc", "roi_heads.box3d_head.fc6"),
    "gate": ("roi_heads.fusion.gate",),
    "camera": ("camera_head.fc.0", "camera_head.out"),
    "trunk": ("backbone.body.conv1", "rpn.head.conv"),
}


def test_gradients_reach_every_branch(images):
    model = build_model(ModelConfig.tiny(camera_head=True))
    losses = _train_losses(model, images, [make_target(), make_target()])
    sum(losses.values()).backward()
    params = dict(model.named_parameters())
    for branch, prefixes in BRANCHES.items():
        for prefix in prefixes:
            grads = [p.grad for n, p in params.items() if n.startswith(prefix)]
            assert grads, f"{branch}: no parameters under {prefix}"
            assert all(g is not None and torch.isfinite(g).all() and g.abs().sum() > 0 for g in grads), prefix


@pytest.mark.parametrize("name, absent_params, absent_losses", [
    ("S1", ("roi_heads.pp_", "roi_heads.fusion.gate", "roi_heads.heatmap"),
     ("loss_pp", "loss_d1", "loss_d2", "loss_grav")),
    ("S2", ("roi_heads.fusion.gate",), ()),
    ("S3", (), ()),
    ("S4", (), ("loss_d1", "loss_d2", "loss_grav")),
    ("S5", (), ("loss_proj",)),
    ("S6", ("roi_heads.pp_", "roi_heads.fusion.gate", "roi_heads.heatmap"),
     ("loss_pp", "loss_d1", "loss_d2", "loss_grav", "loss_proj")),
])
def test_ablation_switches_remove_their_part(images, name, absent_params, absent_losses):
    """Each row lacks exactly its parameters and loss terms; every other term of the full model is there."""
    model = build_model(ablation(name, ModelConfig.tiny()))
    names = [n for n, _ in model.named_parameters()]
    for prefix in absent_params:
        assert not [n for n in names if n.startswith(prefix)], prefix
    gates = []
    model.roi_heads.fusion.register_forward_hook(lambda m, i, o: gates.append(o[1]))
    targets = [make_target(), make_target()]
    losses = _train_losses(model, images, targets)
    full = _train_losses(build_model(ModelConfig.tiny()), images, targets)
    assert set(losses) == set(full) - set(absent_losses) | ({"loss_offset"} if name in ("S1", "S6") else set())
    assert all(torch.isfinite(v) for v in losses.values())
    if name in ("S1", "S6"):
        assert "loss_offset" in losses
        assert gates == [None]
    if name == "S2":
        assert gates == [None]
    if name == "S3":
        assert len(gates[0]) > 0 and set(gates[0].unique().tolist()) <= {0.0, 1.0}
        sum(losses.values()).backward()
        assert model.roi_heads.fusion.gate.weight.grad.abs().sum() > 0  # straight-through
    out = _eval(model, images, [camera_of(t) for t in targets])
    assert out[0]["points"].shape[1:] == (9, 2) and torch.isfinite(out[0]["boxes3d"]).all()


def test_hard_gate_outputs_only_zero_or_one():
    fusion = Fusion("hard_gate", 16)
    f_3d, f_pp = torch.randn(50, 16), torch.randn(50, 16, requires_grad=True)
    fused, g = fusion(f_3d, f_pp)
    assert set(g.unique().tolist()) == {0.0, 1.0}
    torch.testing.assert_close(fused, f_3d + g.detach()[:, None] * f_pp)


def test_heatmap_branch(images):
    model = build_model(ModelConfig.tiny(pp_branch="heatmap"))
    assert not [n for n, _ in model.named_parameters() if n.startswith("roi_heads.pp_predictor")]
    targets = [make_target(), make_target()]
    losses = _train_losses(model, images, targets)
    assert {"loss_pp", "loss_d1", "loss_proj"} <= set(losses)
    sum(losses.values()).backward()
    assert model.roi_heads.heatmap_branch.predictor.kps_score_lowres.weight.grad.abs().sum() > 0
    out = _eval(model, images, [camera_of(t) for t in targets])
    assert out[0]["points"].shape[1:] == (9, 2)


def test_image_without_objects(images):
    model = build_model(ModelConfig.tiny())
    empty = make_target(boxes3d=torch.zeros(0, 7), labels=torch.zeros(0, dtype=torch.int64))
    losses = _train_losses(model, images, [empty, empty])
    assert all(torch.isfinite(v) for v in losses.values())
    for key in REGRESSION_KEYS:
        assert losses[key] == 0, key
    assert losses["loss_cls"] > 0
    sum(losses.values()).backward()


def test_ignored_objects_are_neither_positive_nor_negative(images):
    model = build_model(ModelConfig.tiny())
    target = make_target(ignore=torch.tensor([True, True]))
    losses = _train_losses(model, images, [target, target])
    for key in REGRESSION_KEYS:  # no positives
        assert losses[key] == 0, key
    heads = model.roi_heads
    box = target["boxes"][0]
    near = torch.stack([box, box + 0.5, box - 0.5])  # IoU > 0.5 with the ignored object
    far = torch.tensor([[100.0, 100.0, 120.0, 120.0]])
    t = {"boxes": target["boxes"], "labels": torch.tensor([-1, -1])}
    props, _, labels, _ = heads.select_training_samples([torch.cat([near, far])], [t])
    assert (labels[0] == 0).sum() == 1 and not (labels[0] > 0).any()
    torch.testing.assert_close(props[0][labels[0] == 0], far)
    # RPN: anchors on the ignored object are not negatives either
    anchors = torch.cat([near, far])
    rpn_labels, _ = model.rpn.assign_targets_to_anchors(
        [anchors], [{"boxes": torch.zeros(0, 4), "ignore_boxes": target["boxes"][:1]}])
    assert rpn_labels[0].tolist() == [-1.0, -1.0, -1.0, 0.0]


def test_bad_targets_named(images):
    model = build_model(ModelConfig.tiny())
    bad = make_target()
    bad["boxes"][1] = torch.tensor([10.0, 10.0, 10.0, 20.0])
    with pytest.raises(ValueError, match=r"targets\[1\]\['boxes'\]\[1\]"):
        _train_losses(model, images, [make_target(), bad])
    missing = {k: v for k, v in make_target().items() if k != "points"}
    with pytest.raises(ValueError, match="points"):
        _train_losses(model, images, [missing, missing])


def test_outputs_in_input_pixels():
    """A 64 px image and its 2× upsampling reach the network as the same tensor: outputs scale by 2."""
    model = build_model(ModelConfig.tiny())
    small = torch.rand(3, 64, 64, generator=torch.Generator().manual_seed(1))
    big = F.interpolate(small[None], size=(128, 128), mode="bilinear", align_corners=False)[0]
    t = make_target()
    K_small = scale_intrinsics(t["K"], 0.5, 0.5)
    out_big = _eval(model, [big], [camera_of(t)])[0]
    out_small = _eval(model, [small], [{"K": K_small, "pitch": t["pitch"], "roll": t["roll"]}])[0]
    assert len(out_big["boxes"]) > 0
    torch.testing.assert_close(scale_points(out_small["boxes"], 2.0, 2.0), out_big["boxes"], atol=1e-3, rtol=1e-4)
    torch.testing.assert_close(scale_points(out_small["points"], 2.0, 2.0), out_big["points"], atol=1e-3, rtol=1e-4)
    torch.testing.assert_close(out_small["boxes3d"], out_big["boxes3d"], atol=1e-4, rtol=1e-4)


def test_batched_equals_per_image(images):
    model = build_model(ModelConfig.tiny())
    targets = [make_target(), make_target(pitch=-0.1, roll=0.1)]
    cams = [camera_of(t) for t in targets]
    batched = _eval(model, images, cams)
    for i in range(2):
        alone = _eval(model, [images[i]], [cams[i]])[0]
        assert len(alone["boxes"]) == len(batched[i]["boxes"]) > 0
        for key in ("boxes", "labels", "scores", "points", "boxes3d"):
            torch.testing.assert_close(alone[key], batched[i][key], atol=1e-4, rtol=1e-4)

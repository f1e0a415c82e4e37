"""Latency of PerspectiveNet against torchvision's FasterRCNN with the same backbone and input.

For each preset: both models randomly initialised, same backbone, RPN and box-head settings
and the same 640×480 input; eval latency (median of N) and one training step (forward +
backward on a batch of two images with two objects each). The two models are timed in
alternation, so load from other processes hits both alike. Detections are forced to the
worst case (score threshold 0, so every image keeps ``box_detections_per_img`` boxes for
the perspective/3D branches). Because whole-model timings on a loaded machine are noisy,
the cost of the extra branches is also measured directly: the RoI heads against their own
plain Faster R-CNN part on the same features and proposals (``extra_branches_over_fasterrcnn``
= that difference / the FasterRCNN eval CPU time; the target is ≤ 0.15).

Usage::

    python bench/bench_model.py [--presets paper compact] [--n 5] [--train-n 2] [--threads 2] [--out f.json]
                                [--shipped] [--checkpoint PATH] [--device cpu|cuda] [--short-side PX]

``--shipped`` adds the shipped model (its config and weights read from the checkpoint file),
timed the same way against a FasterRCNN built from that config.

Prints a JSON of the figures (seconds) and the ratios PerspectiveNet / FasterRCNN: wall-clock
medians (``*_s``, and ``*_fps`` = 1 / the eval median) and process CPU-time medians (``*_cpu_s``,
all threads summed). On a shared machine the CPU times of a ``--threads 1`` run are the steadier
estimate of unloaded latency.

``--device cuda`` runs both models on the GPU and synchronises it before each clock reading; there
the RoI-head comparison (``extra_branches_*``) is in wall seconds, since CPU time does not measure
GPU work. ``--short-side PX`` sets the presets' input short side (``min_size``; the long-side cap
keeps the preset's ratio; the paper preset's own is 800 px); checkpoints keep their own.
``--train-n 0`` skips the training steps (their figures are then ``null``).
"""
from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch

from torchvision.models.detection import FasterRCNN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.roi_heads import RoIHeads
from torchvision.ops import MultiScaleRoIAlign

from perspectivenet_core.device import resolve_device
from perspectivenet_core.geometry import perspective_points, scale_intrinsics
from perspectivenet_core.model import ModelConfig, build_model
from perspectivenet_core.model.backbone import build_backbone

WIDTH, HEIGHT = 640, 480
K = torch.tensor([[520.0, 0.0, 319.5], [0.0, 520.0, 239.5], [0.0, 0.0, 1.0]])


def faster_rcnn(cfg: ModelConfig) -> FasterRCNN:
    """A torchvision FasterRCNN with PerspectiveNet's backbone, RPN and 2D box branch settings."""
    backbone, anchors, names = build_backbone(cfg)
    S, ch = cfg.roi_size, cfg.fpn_channels
    return FasterRCNN(
        backbone, min_size=cfg.min_size, max_size=cfg.max_size, image_mean=list(cfg.image_mean),
        image_std=list(cfg.image_std), rpn_anchor_generator=anchors,
        rpn_pre_nms_top_n_train=cfg.rpn_pre_nms_top_n_train, rpn_pre_nms_top_n_test=cfg.rpn_pre_nms_top_n_test,
        rpn_post_nms_top_n_train=cfg.rpn_post_nms_top_n_train, rpn_post_nms_top_n_test=cfg.rpn_post_nms_top_n_test,
        rpn_batch_size_per_image=cfg.rpn_batch_size_per_image,
        box_roi_pool=MultiScaleRoIAlign(names, S, cfg.sampling_ratio),
        box_head=TwoMLPHead(ch * S * S, cfg.fc_dim), box_predictor=FastRCNNPredictor(cfg.fc_dim, cfg.num_classes + 1),
        box_score_thresh=0.0, box_nms_thresh=cfg.box_nms_thresh, box_detections_per_img=cfg.box_detections_per_img,
        box_batch_size_per_image=cfg.box_batch_size_per_image,
    )


def targets(device: torch.device = torch.device("cpu")) -> list[dict[str, torch.Tensor]]:
    boxes3d = torch.tensor([[-0.6, 0.4, 3.0, 0.8, 0.9, 0.6, 0.4], [0.8, 0.3, 4.5, 1.2, 0.8, 0.6, -0.8]])
    pitch, roll = torch.tensor(0.15), torch.tensor(0.02)
    pts = perspective_points(boxes3d, K, pitch, roll)
    boxes = torch.cat([pts.amin(1), pts.amax(1)], -1)
    t = {"boxes": boxes, "labels": torch.tensor([3, 7]), "boxes3d": boxes3d, "points": pts, "K": K,
         "pitch": pitch, "roll": roll, "ignore": torch.zeros(2, dtype=torch.bool)}
    t = {k: v.to(device) for k, v in t.items()}
    return [t, dict(t)]


def _sync(device: torch.device) -> None:
    """Wait for the device's queued work (a no-op on the CPU), so a clock reading covers it."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _time(fn, cpu: list[float], device: torch.device = torch.device("cpu")) -> float:
    """Wall seconds of ``fn()`` (device work included); its process CPU seconds (all threads) go to ``cpu``."""
    _sync(device)
    c, t = time.process_time(), time.perf_counter()
    fn()
    _sync(device)
    cpu.append(time.process_time() - c)
    return time.perf_counter() - t


def _head_cost(pnet, image, cams, n: int, device: torch.device = torch.device("cpu")) -> tuple[float, float]:
    """CPU seconds (wall seconds on a GPU) of PerspectiveNet's RoI heads and of their plain Faster R-CNN part.

    Same inputs for both. The plain part is torchvision's ``RoIHeads.forward`` run on the same
    module (box branch and post-processing only), so the difference is what the perspective/3D
    branches add.
    """
    with torch.inference_mode():
        images, _ = pnet.transform(image)
        (h, w), (h0, w0) = images.image_sizes[0], image[0].shape[-2:]
        cams = [{**cams[0], "K": scale_intrinsics(cams[0]["K"], w / w0, h / h0)}]
        feats = pnet.backbone(images.tensors)
        props, _ = pnet.rpn(images, feats)
        full, plain, full_wall, plain_wall = [], [], [], []
        for _ in range(n + 1):
            full_wall.append(_time(lambda: pnet.roi_heads(feats, props, images.image_sizes, None, cams,
                                                          pnet.class_mean_sizes), full, device))
            plain_wall.append(_time(lambda: RoIHeads.forward(pnet.roi_heads, feats, props, images.image_sizes),
                                    plain, device))
    if device.type == "cuda":
        full, plain = full_wall, plain_wall
    return statistics.median(full[1:]), statistics.median(plain[1:])


def preset_config(name: str, short_side: int | None = None) -> ModelConfig:
    """Preset ``name``'s ModelConfig; ``short_side`` replaces its ``min_size`` (the long-side cap keeps its ratio)."""
    cfg = getattr(ModelConfig, name)()
    if short_side is None:
        return cfg
    if short_side < 16:
        raise ValueError(f"--short-side must be >= 16 px; got {short_side}")
    return getattr(ModelConfig, name)(min_size=short_side, max_size=round(short_side * cfg.max_size / cfg.min_size))


def bench_preset(name: str, n: int, train_n: int, checkpoint: Path | None = None, *,
                 device: torch.device = torch.device("cpu"), short_side: int | None = None) -> dict[str, float]:
    """One preset's figures; with ``checkpoint``, its model (weights and config, from the file) instead."""
    torch.manual_seed(0)
    if checkpoint is not None:
        from perspectivenet_core.checkpoint import load_model

        pnet, meta = load_model(checkpoint)
        cfg = meta.model_config()
    else:
        cfg = preset_config(name, short_side)
        pnet = build_model(cfg)
    frcnn = faster_rcnn(cfg)
    pnet, frcnn = pnet.to(device), frcnn.to(device)
    pnet.roi_heads.score_thresh = 0.0
    image = [torch.rand(3, HEIGHT, WIDTH, device=device)]
    cams = [{"K": K.to(device), "pitch": torch.tensor(0.15, device=device), "roll": torch.tensor(0.02, device=device)}]

    def infer(model, *args):
        with torch.inference_mode():
            return model(image, *args)

    pnet.eval()
    frcnn.eval()
    for _ in range(2):  # warm-up
        infer(pnet, None, cams), infer(frcnn)
    p_eval, f_eval, p_eval_cpu, f_eval_cpu = [], [], [], []
    for _ in range(n):
        p_eval.append(_time(lambda: infer(pnet, None, cams), p_eval_cpu, device))
        f_eval.append(_time(lambda: infer(frcnn), f_eval_cpu, device))
    n_det = len(infer(pnet, None, cams)[0]["boxes"])
    head_full, head_2d = _head_cost(pnet, image, cams, n, device)
    med = statistics.median
    # The FasterRCNN eval time in the unit of the head costs (CPU seconds; wall seconds on a GPU).
    f_eval_head_unit = med(f_eval) if device.type == "cuda" else med(f_eval_cpu)
    report = {
        "perspectivenet_eval_s": med(p_eval), "fasterrcnn_eval_s": med(f_eval),
        "eval_ratio": med(p_eval) / med(f_eval), "detections_per_image": n_det,
        "perspectivenet_fps": 1.0 / med(p_eval), "fasterrcnn_fps": 1.0 / med(f_eval),
        "roi_heads_cpu_s": head_full, "roi_heads_2d_only_cpu_s": head_2d,
        "extra_branches_cpu_s": head_full - head_2d,
        "extra_branches_over_fasterrcnn": (head_full - head_2d) / f_eval_head_unit,
        "perspectivenet_eval_cpu_s": med(p_eval_cpu), "fasterrcnn_eval_cpu_s": med(f_eval_cpu),
        "eval_cpu_ratio": med(p_eval_cpu) / med(f_eval_cpu),
        "perspectivenet_params_M": sum(p.numel() for p in pnet.parameters()) / 1e6,
        "fasterrcnn_params_M": sum(p.numel() for p in frcnn.parameters()) / 1e6,
        "min_size": cfg.min_size, "max_size": cfg.max_size, "device": str(device),
        "eval_samples": n, "train_samples": train_n,
    }
    report.update(_train_steps(pnet, frcnn, train_n, device))
    return report


def _train_steps(pnet, frcnn, train_n: int, device: torch.device) -> dict[str, float | None]:
    """Median training step (forward + backward, batch of two) of both models; ``None`` each if ``train_n`` is 0."""
    keys = ("perspectivenet_train_step_s", "fasterrcnn_train_step_s", "train_ratio", "perspectivenet_train_step_cpu_s",
            "fasterrcnn_train_step_cpu_s", "train_cpu_ratio")
    if train_n < 1:
        return dict.fromkeys(keys)
    pnet.train()
    pnet.set_consistency_losses(True)
    frcnn.train()
    imgs, tg = [torch.rand(3, HEIGHT, WIDTH, device=device) for _ in range(2)], targets(device)
    ftg = [{"boxes": t["boxes"], "labels": t["labels"]} for t in tg]

    def step(model, t):
        model.zero_grad(set_to_none=True)
        sum(model(imgs, t).values()).backward()

    step(pnet, tg), step(frcnn, ftg)  # warm-up
    p_train, f_train, p_train_cpu, f_train_cpu = [], [], [], []
    for _ in range(train_n):
        p_train.append(_time(lambda: step(pnet, tg), p_train_cpu, device))
        f_train.append(_time(lambda: step(frcnn, ftg), f_train_cpu, device))
    med = statistics.median
    return dict(zip(keys, (med(p_train), med(f_train), med(p_train) / med(f_train), med(p_train_cpu),
                           med(f_train_cpu), med(p_train_cpu) / med(f_train_cpu))))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["paper", "compact"], choices=["paper", "compact", "tiny"])
    parser.add_argument("--n", type=int, default=5, help="eval repetitions per model (median)")
    parser.add_argument("--train-n", type=int, default=2, help="training steps per model (median; 0: none)")
    parser.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    parser.add_argument("--device", default="cpu", choices=["cpu", "cuda"],
                        help="where both models run (default cpu; cuda synchronises before each clock reading)")
    parser.add_argument("--short-side", type=int, default=None, metavar="PX",
                        help="the presets' input short side (default: each preset's own; paper 800)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    parser.add_argument("--shipped", action="store_true",
                        help="also the shipped model (perspectivenet_core/models/default.safetensors: its own config "
                             "and weights), as preset 'shipped'")
    parser.add_argument("--checkpoint", type=Path, default=None, help="also this checkpoint, as preset 'checkpoint'")
    return parser


def main(argv: list[str] | None = None) -> dict:
    """Run the benchmark of ``argv`` (the command line's by default); prints and returns the report."""
    args = build_parser().parse_args(argv)
    device = resolve_device(args.device)
    torch.set_num_threads(args.threads)
    presets = {name: bench_preset(name, args.n, args.train_n, device=device, short_side=args.short_side)
               for name in args.presets}
    if args.shipped:
        from perspectivenet_core.predictor import default_checkpoint_path

        presets["shipped"] = bench_preset("shipped", args.n, args.train_n, default_checkpoint_path(), device=device)
        presets["shipped"]["checkpoint"] = str(default_checkpoint_path())
    if args.checkpoint is not None:
        presets["checkpoint"] = bench_preset("checkpoint", args.n, args.train_n, args.checkpoint, device=device)
        presets["checkpoint"]["checkpoint"] = str(args.checkpoint)
    report = {"input": [WIDTH, HEIGHT], "threads": args.threads, "device": str(device), "torch": torch.__version__,
              "presets": presets}
    if device.type == "cuda":
        report["device_name"] = torch.cuda.get_device_name(device)
    text = json.dumps(report, indent=2)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    return report


if __name__ == "__main__":
    main()

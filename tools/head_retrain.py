"""Retrain only the 3D head of a trained model on its fixed features: do the RoI features carry the yaw?

A checkout tool for the head-collapse question (docs/model-selection.md "Head health"): the trunk,
FPN, RPN, 2D and perspective-point parts of ``--model`` stay as they are; the 3D branch's hidden
layers, its predictor and the fusion gate start afresh (seeded) and train for ``--steps`` steps on the
training set (from its feature cache), with one of three inputs (``--variant``):

- ``raw``: the RoI features as the model has them;
- ``rms``: the same features, each RoI's divided by its root mean square (scale removed, nothing added);
- ``blind``: zeros in place of the RoI features and of the perspective-point features, so the head
  sees only the class (the class-specific outputs): its loss is the image-blind floor of each 3D loss.

If ``rms`` falls clearly below the ``blind`` floor and ``raw`` does not, the features hold the answer
and their scale kept the head from reading it.

    tools/head_retrain.py --model M --data CACHE/synthrooms/train/synthrooms.json --out DIR
        [--variant raw|rms|blind] [--steps 1000] [--threads N] [--config config/train_frozen.yaml]
    tools/head_retrain.py --compare DIR [DIR ...] [--plot curves.png] [--window 50]

The run folder holds the trainer's usual ``log.jsonl`` (``loss_ori``, ``loss_dis``, ``loss_size`` per
step), so :func:`perspectivenet_core.engine.curves.read_log` reads it; ``summary.json`` gives the
mean of each 3D loss over the last quarter of the steps.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import torch
from torch import Tensor, nn

REPO = Path(__file__).resolve().parents[1]
VARIANTS = ("raw", "rms", "blind")
#: The parts that train afresh (state-dict prefixes); everything else keeps the model's weights, frozen.
HEAD_PREFIXES = ("roi_heads.box3d_head.", "roi_heads.box3d_predictor.", "roi_heads.fusion.")
#: The 3D losses reported (those the 3D head's outputs alone decide).
LOSS_KEYS = ("loss_ori", "loss_dis", "loss_size")


def rms_normalised(x: Tensor, eps: float = 1e-6) -> Tensor:
    """Each RoI's features (Tensor[N, ...]) divided by their root mean square."""
    flat = x.flatten(1)
    return x / flat.pow(2).mean(1).add(eps).sqrt().view(-1, *([1] * (x.dim() - 1)))


def prepare_head_only(model: nn.Module, variant: str, seed: int) -> list[str]:
    """Freeze all but the 3D head, re-initialise it (seeded), and install ``variant``'s input; trainable names."""
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}; expected one of {VARIANTS}")
    torch.manual_seed(seed)
    heads = model.roi_heads
    for module in (heads.box3d_head, heads.box3d_predictor, heads.fusion):
        for layer in module.modules():
            if isinstance(layer, nn.Linear):
                layer.reset_parameters()
    trainable = []
    for name, p in model.named_parameters():
        p.requires_grad_(name.startswith(HEAD_PREFIXES))
        if p.requires_grad:
            trainable.append(name)
    if variant == "rms":
        heads.box3d_head.register_forward_pre_hook(lambda _m, args: (rms_normalised(args[0]),))
    elif variant == "blind":
        heads.box3d_head.register_forward_pre_hook(lambda _m, args: (torch.zeros_like(args[0]),))
        heads.fusion.register_forward_pre_hook(
            lambda _m, args: (args[0], None if args[1] is None else torch.zeros_like(args[1])))
    return trainable


def compare(runs: list[Path], out: Path | None, window: int = 50, keys: tuple[str, ...] = ("loss_ori", "loss_dis")
            ) -> str:
    """Markdown table of each run's ``keys`` per ``window`` steps (and a plot of them into ``out``)."""
    from perspectivenet_core.engine.curves import read_log

    logs = {run.name: read_log(run / "log.jsonl")[0] for run in runs}
    steps = min(len(records) for records in logs.values())
    ends = list(range(window, steps + 1, window))
    means = {(key, name): [sum(r[key] for r in records[end - window:end]) / window for end in ends]
             for key in keys for name, records in logs.items()}
    columns = [(key, name) for key in keys for name in logs]
    rows = ["| steps | " + " | ".join(f"{name} {key}" for key, name in columns) + " |",
            "|---|" + "---|" * len(columns)]
    for i, end in enumerate(ends):
        rows.append(f"| {end - window + 1}–{end} | " + " | ".join(f"{means[c][i]:.3f}" for c in columns) + " |")
    if out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(keys), figsize=(5 * len(keys), 3.6), squeeze=False)
        for ax, key in zip(axes[0], keys):
            for name in logs:
                ax.plot(ends, means[(key, name)], label=name)
            ax.set_xlabel("step (only the 3D head trains)")
            ax.set_title(f"{key} (mean of {window} steps)")
            ax.grid(alpha=0.3)
            ax.legend()
        fig.tight_layout()
        fig.savefig(out, dpi=100)
        plt.close(fig)
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", type=Path, help="the trained checkpoint whose features are used")
    p.add_argument("--data", type=Path, help="training set (Omni3D JSON)")
    p.add_argument("--out", type=Path, help="run folder (resumes if it holds the same run)")
    p.add_argument("--variant", choices=VARIANTS, default="raw")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--config", type=Path, default=REPO / "config" / "train_frozen.yaml",
                   help="training config whose data settings and optimiser are used (its model is --model's)")
    p.add_argument("--compare", type=Path, nargs="+", metavar="RUN", default=None,
                   help="instead of training: these runs' 3D losses per --window steps (and --plot PNG)")
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--window", type=int, default=50)
    args = p.parse_args(argv)
    if args.compare:
        print(compare(args.compare, args.plot, args.window))
        return 0
    missing = [f"--{name}" for name in ("model", "data", "out") if getattr(args, name) is None]
    if missing:
        p.error(f"the following arguments are required to train: {', '.join(missing)}")
    if args.threads:
        torch.set_num_threads(args.threads)

    from perspectivenet_core.checkpoint import load_checkpoint, load_state_strict
    from perspectivenet_core.engine.cli import build_trainer
    from perspectivenet_core.engine.config import load_train_config
    from perspectivenet_core.engine.trainer import make_optimizer

    state, meta = load_checkpoint(args.model)
    base = load_train_config(args.config)
    cfg = dataclasses.replace(base, model=meta.model_config(), max_iters=args.steps, lr=args.lr,
                              lr_steps=(), warmup_iters=min(100, args.steps // 10), consistency_from=args.steps + 1,
                              checkpoint_every=args.steps, eval_every=0, seed=args.seed)
    trainer = build_trainer(cfg, args.data, args.out, device=torch.device("cpu"))
    load_state_strict(trainer.model, {**state, "class_mean_sizes": trainer.model.class_mean_sizes}, args.model)
    trainable = prepare_head_only(trainer.model, args.variant, args.seed)
    trainer.optimizer = make_optimizer(cfg, trainer.model)
    print(f"[head_retrain] {args.variant}: {len(trainable)} tensors train "
          f"({sum(p.numel() for p in trainer.model.parameters() if p.requires_grad)} weights)", file=sys.stderr)
    result = trainer.train()
    tail = [r for r in result.losses if r["iter"] > args.steps * 3 // 4] or result.losses
    summary = {"variant": args.variant, "model": str(args.model), "steps": args.steps, "lr": args.lr,
               "last_quarter_mean": {k: sum(r[k] for r in tail) / len(tail)
                                     for k in LOSS_KEYS if tail and k in tail[0]}}
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())

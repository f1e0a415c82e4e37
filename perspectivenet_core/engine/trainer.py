"""The training loop: SGD steps, checkpoints, exact resume, logging and an evaluation hook.

A run lives in one folder ``RUN_DIR``:

- ``log.jsonl``: one JSON object per logged step (``iter`` = steps done, ``lr``, ``loss`` and
  every ``loss_*``, ``image_ids`` of the global batch, ``time_s``, ``it_s``, ``cpu_s``: the process's
  CPU seconds in training steps so far, all threads) and per
  evaluation (``"split": "val"``);
- ``train_state.safetensors``: what a resume reads — weights, optimizer, RNG states,
  iteration, wall time and the TrainConfig (self-contained, so an interrupted write of
  ``last`` cannot leave parts that disagree);
- ``last.safetensors``: the model of the last checkpoint (checkpoint.py's format);
- ``model.safetensors``: the final model, written when ``max_iters`` is reached;
- ``curves.png``: learning curves drawn from ``log.jsonl``; ``tb/``: TensorBoard, if installed.

Exact resume: everything random is a function of the seed and the iteration — the data
order (distributed.py), each sample's augmentation (drawn from (seed, epoch, index) by the
dataset) and the model's RPN/RoI sampling (the torch RNG is reseeded before each forward chunk from
the chunk's first sample number) — and the optimizer state and RNG states are restored, so
a resumed run reproduces the uninterrupted one step for step.
"""
from __future__ import annotations

import contextlib
import json
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset

from ..checkpoint import load_checkpoint, load_state_strict, make_provenance, save_checkpoint
from ..model.backbone import pretrained_prefix
from ..model.trunk_features import TrunkFeatures
from .config import TrainConfig
from .distributed import (
    DistInfo, IterationBatchSampler, all_gather_ints, all_reduce_mean, barrier, epoch_permutation,
)
from .state import load_state, rng_state, save_state, set_rng_state

logger = logging.getLogger(__name__)

#: Called as ``hook(model, iteration)`` (unwrapped model, steps done) → flat metrics to log.
EvalHook = Callable[[nn.Module, int], dict[str, float]]

#: State-dict prefix of the camera head (a fine-tune may add one: :meth:`Trainer.init_weights`).
CAMERA_HEAD_PREFIX = "camera_head."
LOG_FILE, LAST_FILE, STATE_FILE, FINAL_FILE, CURVES_FILE = (
    "log.jsonl", "last.safetensors", "train_state.safetensors", "model.safetensors", "curves.png")


#: Independent random streams drawn per sample.
AUGMENT_STREAM, SAMPLING_STREAM = 0, 1


def sample_seed(seed: int, sample_number: int, stream: int = AUGMENT_STREAM) -> int:
    """A 63-bit seed for global sample ``sample_number`` of a run seeded ``seed``, one per ``stream``."""
    state = np.random.SeedSequence([seed, sample_number, stream]).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


class SampleSource(Dataset):
    """Global sample number → ``(image, target, sample number)`` of the run's data order.

    Sample ``p`` is dataset item ``epoch_permutation(n, seed, p // n)[p % n]`` of epoch
    ``p // n``; the dataset's augmentation is drawn for that epoch (``set_epoch``, as
    SceneDataset's draws depend only on ``(seed, epoch, index)``), so it does not depend on
    DataLoader workers, the number of processes or where a run was resumed.
    """

    def __init__(self, dataset: Dataset, seed: int) -> None:
        self.dataset, self.seed, self.n = dataset, seed, len(dataset)  # type: ignore[arg-type]
        if self.n < 1:
            raise ValueError("the training set is empty")
        self._perm: tuple[int, np.ndarray] | None = None

    def __len__(self) -> int:  # not used for sampling; the batch sampler yields sample numbers
        return self.n

    def locate(self, sample_number: int) -> tuple[int, int]:
        """``(dataset index, epoch)`` of a global sample number."""
        epoch, offset = divmod(sample_number, self.n)
        if self._perm is None or self._perm[0] != epoch:
            self._perm = (epoch, epoch_permutation(self.n, self.seed, epoch))
        return int(self._perm[1][offset]), epoch

    def __getitem__(self, sample_number: int) -> tuple[Tensor, dict[str, Tensor], int]:
        index, epoch = self.locate(sample_number)
        set_epoch = getattr(self.dataset, "set_epoch", None)
        if callable(set_epoch):
            set_epoch(epoch)
        image, target = self.dataset[index]
        return image, target, sample_number


def _collate(batch: list[tuple[Tensor, dict[str, Tensor], int]]) -> list[tuple[Tensor, dict[str, Tensor], int]]:
    return batch


def _to(target: dict[str, Any], device: torch.device) -> dict[str, Any]:
    return {k: v.to(device, non_blocking=True) if isinstance(v, Tensor) else v for k, v in target.items()}


@dataclass
class TrainResult:
    """What a finished (or already finished) run reports."""

    out_dir: Path
    start_iter: int  # iteration the run (re)started from
    iterations: int  # steps done in total
    final_checkpoint: Path | None  # model.safetensors (rank 0), None on other ranks
    losses: list[dict[str, float]]  # the logged values of the steps run in this call


def param_groups(cfg: TrainConfig, model: nn.Module) -> list[dict[str, Any]]:
    """The trainable parameters as optimizer groups, each with its ``lr_scale`` (of ``cfg.lr_at``).

    One group (scale 1) unless ``cfg.pretrained_lr``: then the new parameters (scale 1) and the
    pretrained ones that train (those ``backbone_weights`` filled; scale ``pretrained_lr / lr``).
    """
    named = [(name, p) for name, p in model.named_parameters() if p.requires_grad]
    prefix = pretrained_prefix(cfg.model)
    if cfg.pretrained_lr is None or prefix is None:
        return [{"params": [p for _, p in named], "lr_scale": 1.0}]
    pretrained = [p for name, p in named if name.startswith(prefix)]
    if not pretrained:
        raise ValueError(f"pretrained_lr={cfg.pretrained_lr}: no trainable parameter under {prefix!r} "
                         "(is the whole trunk frozen?)")
    new = [p for name, p in named if not name.startswith(prefix)]
    return [{"params": new, "lr_scale": 1.0}, {"params": pretrained, "lr_scale": cfg.pretrained_lr / cfg.lr}]


def make_optimizer(cfg: TrainConfig, model: nn.Module) -> torch.optim.Optimizer:
    """SGD with momentum, or AdamW, over the trainable parameters (lr set per step and group by ``cfg.lr_at``)."""
    groups = param_groups(cfg, model)
    for group in groups:
        group["lr"] = cfg.lr_at(0) * group["lr_scale"]
    if cfg.optimizer == "adamw":
        return torch.optim.AdamW(groups, lr=cfg.lr_at(0), betas=(cfg.momentum, 0.999), weight_decay=cfg.weight_decay)
    return torch.optim.SGD(groups, lr=cfg.lr_at(0), momentum=cfg.momentum, weight_decay=cfg.weight_decay)


def _inputs(part: list[tuple[Any, dict[str, Tensor], int]], device: torch.device) -> list[Tensor] | TrunkFeatures:
    """A chunk's network input: its images, or its cached trunk outputs as one float32 batch."""
    if isinstance(part[0][0], TrunkFeatures):
        return TrunkFeatures.cat([x for x, _, _ in part]).to(device)
    return [img.to(device) for img, _, _ in part]


class Trainer:
    """Trains ``model`` on ``train_set`` as ``cfg`` says, in ``out_dir``, resuming what is there.

    Args:
        cfg: the training config (``cfg.model`` must be the model's config).
        model: the (unwrapped) PerspectiveNet on ``device``.
        train_set: a SceneDataset-like dataset of ``(image, target)``.
        out_dir: the run folder.
        device: where ``model`` lives.
        class_names: names of the model's classes, stored in checkpoints.
        info: the process group position (single process by default).
        eval_hook: run on rank 0 every ``cfg.eval_every`` steps and at the end.
        data_desc: provenance description of the training data (e.g. the JSON path).
        progress: show a tqdm bar on rank 0.
    """

    def __init__(self, cfg: TrainConfig, model: nn.Module, train_set: Dataset, *, out_dir: str | Path,
                 device: torch.device, class_names: Sequence[str], info: DistInfo = DistInfo(),
                 eval_hook: EvalHook | None = None, data_desc: str | None = None, progress: bool = True) -> None:
        self.cfg, self.model, self.device, self.info = cfg, model, device, info
        self.out_dir = Path(out_dir)
        self.class_names = list(class_names)
        self.eval_hook, self.data_desc, self.progress = eval_hook, data_desc, progress
        self.source = SampleSource(train_set, cfg.seed)
        self.net: nn.Module = model
        if info.enabled:
            ids = [device.index] if device.type == "cuda" else None
            self.net = DistributedDataParallel(model, device_ids=ids, find_unused_parameters=True)
        self.optimizer = make_optimizer(cfg, model)
        self.wall_time_s = 0.0
        self.cpu_time_s = 0.0  # this process's CPU time in training steps (all its threads), for curves per CPU-minute

    # ---------------------------------------------------------------- resume
    def resume(self) -> int:
        """Load ``train_state`` + ``last`` from ``out_dir`` if present; the iteration to start from."""
        state_path = self.out_dir / STATE_FILE
        if not state_path.exists():
            return 0
        state = load_state(state_path)
        # Read the stored config as a TrainConfig again, so that a run started before a field was added
        # (its default keeps the old behaviour) or renamed (ModelConfig's legacy keys) still resumes.
        try:
            stored = TrainConfig.from_dict(state["train_config"]).to_dict()
        except (TypeError, ValueError) as error:
            raise ValueError(f"{state_path}: its stored train config does not parse: {error}") from error
        current = self.cfg.to_dict()
        if stored != current:
            diff = sorted(k for k in set(stored) | set(current) if stored.get(k) != current.get(k))
            raise ValueError(f"{state_path}: the run was started with a different config (fields {diff} differ); "
                             f"resume with the same config or use another --out folder")
        it = int(state["iteration"])
        load_state_strict(self.model, state["model"], state_path)
        self.optimizer.load_state_dict(state["optimizer"])
        set_rng_state(state["rng"])
        self.wall_time_s = float(state["wall_time_s"])
        self.cpu_time_s = float(state.get("cpu_time_s", 0.0))  # (absent in runs started before it was logged)
        if self.info.is_main:
            self._truncate_log(it)
        return it

    def init_weights(self, path: str | Path) -> None:
        """Start from the weights of checkpoint ``path`` (fine-tuning); optimizer and iteration start afresh.

        The checkpoint must hold this config's architecture (same tensor names and shapes),
        unless ``init_partial`` (an ablation row started from the full model: tensors it lacks
        are dropped, tensors it adds start fresh, shared names must still fit), and with one
        exception: a run with ``camera_head: true`` may start from a checkpoint
        without one (it learns the camera on top of a trained detector); the camera head then
        keeps its fresh initialisation. The class mean sizes stay those of this run's training data.

        Raises:
            CheckpointError: unreadable file or tensors that do not fit the model.
        """
        state, meta = load_checkpoint(path)
        own = self.model.state_dict()
        if "class_mean_sizes" in own:
            state["class_mean_sizes"] = own["class_mean_sizes"]
        adds_camera = self.cfg.model.camera_head and not meta.config.get("camera_head", False)
        # The tensors allowed to keep their fresh initialisation; every other name must fit (load_state_strict).
        fresh = [k for k in own if k not in state and (self.cfg.init_partial or
                                                       (adds_camera and k.startswith(CAMERA_HEAD_PREFIX)))]
        dropped = {k for k in state if k not in own} if self.cfg.init_partial else set()
        state = {k: v for k, v in state.items() if k not in dropped} | {k: own[k] for k in fresh}
        if self.info.is_main and self.cfg.init_partial:
            logger.info("init-from %s (partial): %d tensors dropped, %d start from their initialisation",
                        path, len(dropped), len(fresh))
        elif self.info.is_main and fresh:
            logger.info("init-from %s: it has no camera head; the camera head (%d tensors) starts from its "
                        "initialisation", path, len(fresh))
        load_state_strict(self.model, state, path)

    def _truncate_log(self, iteration: int) -> None:
        """Drop log lines of steps after ``iteration`` (written after the last checkpoint)."""
        path = self.out_dir / LOG_FILE
        if path.exists():
            lines = [ln for ln in path.read_text().splitlines() if ln.strip() and json.loads(ln)["iter"] <= iteration]
            path.write_text("".join(ln + "\n" for ln in lines))

    # ------------------------------------------------------------ checkpoints
    def _provenance(self, iteration: int) -> dict[str, Any]:
        return make_provenance(data=self.data_desc, iterations=iteration, device=str(self.device),
                               world_size=self.info.world_size, wall_time_s=round(self.wall_time_s, 3),
                               seed=self.cfg.seed)

    def save(self, iteration: int, *, final: bool = False) -> Path | None:
        """Write last + train_state (and model.safetensors if ``final``) on rank 0."""
        path = None
        if self.info.is_main:
            kw = dict(config=self.cfg.model, class_names=self.class_names, provenance=self._provenance(iteration))
            # train_state is self-contained (weights included): a crash between the two writes
            # cannot leave a folder whose parts disagree.
            save_state(self.out_dir / STATE_FILE, {
                "iteration": iteration, "model": self.model.state_dict(), "optimizer": self.optimizer.state_dict(),
                "rng": rng_state(), "wall_time_s": self.wall_time_s, "cpu_time_s": self.cpu_time_s,
                "train_config": self.cfg.to_dict()})
            save_checkpoint(self.out_dir / LAST_FILE, self.model, **kw)
            if final:
                path = save_checkpoint(self.out_dir / FINAL_FILE, self.model, **kw)
        barrier(self.info)
        return path

    # ------------------------------------------------------------------ step
    def step(self, iteration: int, batch: list[tuple[Tensor, dict[str, Tensor], int]]) -> dict[str, Any]:
        """One optimizer step on this process's share of the global batch.

        Returns:
            ``lr``, ``loss`` (total) and each ``loss_*``, averaged over processes, and
            ``image_ids`` of the whole global batch (rank order).
        """
        cfg = self.cfg
        lr = cfg.lr_at(iteration)
        for group in self.optimizer.param_groups:
            group["lr"] = lr * group.get("lr_scale", 1.0)  # (a train_state of before param groups has none)
        self.model.set_consistency_losses(iteration >= cfg.consistency_iter)
        self.optimizer.zero_grad(set_to_none=True)
        n = len(batch)
        chunk = cfg.images_per_forward or n
        sums: dict[str, Tensor] = {}
        for c0 in range(0, n, chunk):
            part = batch[c0:c0 + chunk]
            torch.manual_seed(sample_seed(cfg.seed, part[0][2], SAMPLING_STREAM))  # RPN / RoI sampling of this chunk
            sync = c0 + chunk >= n or not isinstance(self.net, DistributedDataParallel)
            with contextlib.nullcontext() if sync else self.net.no_sync():  # type: ignore[union-attr]
                losses = self.net(_inputs(part, self.device), [_to(t, self.device) for _, t, _ in part])
                total = sum(losses.values())
                (total * (len(part) / n)).backward()
            for k, v in losses.items():
                sums[k] = sums.get(k, 0.0) + v.detach() * (len(part) / n)
        names = sorted(sums)
        values = all_reduce_mean(torch.stack([sums[k] for k in names]).float(), self.info).tolist()
        logged = dict(zip(names, values))
        ids = [int(t["image_id"]) if "image_id" in t else -1 for _, t, _ in batch]
        logged = {"loss": sum(values), **logged, "image_ids": all_gather_ints(ids, self.info, self.device)}
        # Non-loss figures of the last forward (e.g. the template mixture's entropy), this process's.
        logged.update(getattr(getattr(self.model, "roi_heads", None), "last_stats", {}))
        if not all(math.isfinite(v) for v in values):
            raise FloatingPointError(f"non-finite loss at iteration {iteration}: {logged}")
        if cfg.grad_clip_norm is not None:
            torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip_norm)
        self.optimizer.step()
        return {"lr": lr, **logged}

    # ------------------------------------------------------------------ loop
    def train(self, until: int | None = None) -> TrainResult:
        """Train from where ``out_dir`` stands to ``max_iters`` (or stop, checkpointed, after step ``until``)."""
        cfg, main = self.cfg, self.info.is_main
        self.out_dir.mkdir(parents=True, exist_ok=True)
        start = self.resume()
        if start == 0 and cfg.init_from:
            self.init_weights(cfg.init_from)
        barrier(self.info)
        stop = cfg.max_iters if until is None else max(start, min(until, cfg.max_iters))
        loader = DataLoader(self.source, batch_sampler=IterationBatchSampler(cfg.batch_size, start, stop, self.info),
                            num_workers=cfg.num_workers, collate_fn=_collate,
                            persistent_workers=False, pin_memory=self.device.type == "cuda")
        bar = _progress(main and self.progress, start, cfg.max_iters)
        board = _tensorboard(self.out_dir) if main else None
        logged_all: list[dict[str, float]] = []
        self.model.train()
        log = (self.out_dir / LOG_FILE).open("a") if main else None
        try:
            t_last, c_last = time.perf_counter(), time.process_time()
            for it, batch in enumerate(loader, start=start):
                values = self.step(it, batch)
                now, c_now = time.perf_counter(), time.process_time()
                dt, t_last = now - t_last, now
                self.wall_time_s += dt
                self.cpu_time_s += c_now - c_last
                c_last = c_now
                done = it + 1
                record = {"iter": done, **values, "time_s": round(dt, 4), "it_s": round(1.0 / max(dt, 1e-9), 3),
                          "cpu_s": round(self.cpu_time_s, 2)}
                logged_all.append(record)
                if log is not None and (done % cfg.log_every == 0 or done == cfg.max_iters):
                    log.write(json.dumps(record) + "\n")
                    log.flush()
                if board is not None:
                    for key, value in values.items():
                        if key == "lr" or key.startswith("loss"):
                            board.add_scalar(f"train/{key}", value, done)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(loss=f"{values['loss']:.3f}", lr=f"{values['lr']:.2g}")
                if done % cfg.checkpoint_every == 0 and done < cfg.max_iters:  # the end saves below
                    self.save(done, final=False)
                    self._plot()  # a long run's curves stay current
                if self.eval_hook is not None and ((cfg.eval_every and done % cfg.eval_every == 0)
                                                   or done == cfg.max_iters):
                    self._evaluate(done, log)
                    t_last, c_last = time.perf_counter(), time.process_time()
        finally:
            if log is not None:
                log.close()
            if bar is not None:
                bar.close()
            if board is not None:
                board.close()
        if stop < cfg.max_iters:  # interrupted on request: checkpoint, no final model
            if stop % cfg.checkpoint_every and stop > start:  # (else the loop just saved and plotted)
                self.save(stop)
                self._plot()
            return TrainResult(self.out_dir, start, stop, None, logged_all)
        final_path = self.out_dir / FINAL_FILE
        if start < cfg.max_iters or not final_path.exists():
            final = self.save(cfg.max_iters, final=True)
        else:  # finished before: nothing to train, nothing to rewrite
            final = final_path if main else None
        self._plot()
        return TrainResult(self.out_dir, start, cfg.max_iters, final, logged_all)

    def _plot(self) -> None:
        """Redraw curves.png from the log (rank 0)."""
        if self.info.is_main and (self.out_dir / LOG_FILE).exists():
            from .curves import plot_curves

            plot_curves(self.out_dir / LOG_FILE, self.out_dir / CURVES_FILE)

    def _evaluate(self, done: int, log: Any) -> None:
        if log is not None:
            with torch.random.fork_rng(devices=[self.device] if self.device.type == "cuda" else []):
                metrics = self.eval_hook(self.model, done)  # type: ignore[misc]
            self.model.train()
            log.write(json.dumps({"iter": done, "split": "val", "cpu_s": round(self.cpu_time_s, 2), **metrics}) + "\n")
            log.flush()
        barrier(self.info)


def _progress(enabled: bool, start: int, total: int) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=start, unit="it", dynamic_ncols=True, desc="train")


def _tensorboard(out_dir: Path) -> Any:
    """A TensorBoard writer in ``out_dir/tb`` if tensorboard is installed (optional), else None."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(log_dir=str(out_dir / "tb"))

"""Training configuration: a typed dataclass, presets, and YAML/JSON override files.

A config file is a mapping of overrides on top of a preset::

    preset: compact          # paper | compact | tiny (default: compact)
    max_iters: 2000
    lr: 0.01
    model:                   # overrides of ModelConfig fields
      backbone_weights: /data/resnet50.pth

Unknown keys are an error naming the key and the file.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..model.config import ModelConfig, upgrade_model_dict

PRESETS = ("paper", "compact", "lite", "tiny")
OPTIMIZERS = ("sgd", "adamw")


@dataclass
class TrainConfig:
    """Everything the training loop needs besides the data. Iterations count optimizer steps."""

    model: ModelConfig = field(default_factory=ModelConfig.compact)  # the network
    # --- data ---
    short_side: int | None = None  # SceneDataset resize of the shorter image side (None: as stored)
    flip_prob: float = 0.5  # probability of the 3D-consistent horizontal flip per sample
    box_jitter: float = 0.0  # random shift of the 2D boxes, as a fraction of their size
    photometric: float = 0.0  # probability of the image-only domain randomisation (colour, blur, noise, JPEG)
    batch_size: int = 4  # GLOBAL batch: images per optimizer step over all processes
    images_per_forward: int | None = None  # forward chunk per process (gradient accumulation); None: all at once
    num_workers: int = 0  # DataLoader workers per process
    # train from the frozen trunk's stored outputs instead of images (needs model.frozen_trunk; only the flip and
    # box jitter augment, from the stored mirror images): None = from images; "auto" = a folder under
    # $PN_CACHE/features/ named by the cache's key (built on first use); or a folder (built if empty, refused if
    # built for another trunk, weights file, image set or input size). engine/feature_cache.py
    feature_cache: str | None = None
    # --- optimiser: SGD with momentum (or AdamW), linear warm-up, step decays ---
    optimizer: str = "sgd"  # "sgd" (the paper's) or "adamw" (betas (momentum, 0.999))
    lr: float = 0.02  # base learning rate for the global batch (of every parameter, unless pretrained_lr)
    # base learning rate of the pretrained parameters that train (those backbone_weights filled), with the same
    # warm-up and decays; None: lr. New layers start from random weights and want a higher rate than these.
    pretrained_lr: float | None = None
    momentum: float = 0.9  # SGD momentum / AdamW beta1
    weight_decay: float = 1e-4
    max_iters: int = 3000  # total optimizer steps
    lr_steps: tuple[int, ...] = (2250, 2700)  # iterations at which lr is multiplied by lr_gamma
    lr_gamma: float = 0.1
    warmup_iters: int = 200  # linear warm-up length (0: none)
    warmup_factor: float = 1e-3  # lr multiplier at iteration 0 of the warm-up
    grad_clip_norm: float | None = 10.0  # clip the global gradient norm (None: no clipping)
    consistency_from: int | None = None  # iteration where L_p, L_proj join; None: the second lr step
    init_from: str | None = None  # checkpoint whose weights start a NEW run (fine-tuning; not a resume)
    # init_from may differ in whole parts: its extra tensors are dropped, missing ones start fresh (ablations)
    init_partial: bool = False
    # --- bookkeeping ---
    seed: int = 0  # data order, augmentation and RoI sampling all derive from it
    checkpoint_every: int = 500  # write last.safetensors + train_state.safetensors every N iterations
    eval_every: int = 0  # run the evaluation hook every N iterations (0: only at the end, if a val set)
    log_every: int = 1  # write a log line every N iterations

    def __post_init__(self) -> None:
        if isinstance(self.model, dict):
            self.model = ModelConfig.from_dict(self.model)
        self.lr_steps = tuple(int(s) for s in self.lr_steps)
        problems = []
        if self.batch_size < 1:
            problems.append(f"batch_size must be >= 1; got {self.batch_size}")
        if self.images_per_forward is not None and self.images_per_forward < 1:
            problems.append(f"images_per_forward must be >= 1 or None; got {self.images_per_forward}")
        if self.max_iters < 1:
            problems.append(f"max_iters must be >= 1; got {self.max_iters}")
        if list(self.lr_steps) != sorted(self.lr_steps):
            problems.append(f"lr_steps must be increasing; got {self.lr_steps}")
        if not 0.0 <= self.flip_prob <= 1.0:
            problems.append(f"flip_prob must be in [0, 1]; got {self.flip_prob}")
        if self.optimizer not in OPTIMIZERS:
            problems.append(f"optimizer must be one of {OPTIMIZERS}; got {self.optimizer!r}")
        if self.lr <= 0:
            problems.append(f"lr must be > 0; got {self.lr}")
        if self.checkpoint_every < 1:
            problems.append(f"checkpoint_every must be >= 1; got {self.checkpoint_every}")
        problems += self._contradictions()
        if problems:
            raise ValueError("invalid TrainConfig: " + "; ".join(problems))

    def _contradictions(self) -> list[str]:
        """Options that cannot hold together (feature cache, frozen trunk, pretrained rate), each naming both."""
        problems = []
        if self.feature_cache is not None:
            if not self.model.frozen_trunk:
                problems.append(f"feature_cache={self.feature_cache!r} needs model.frozen_trunk=True (a trunk that "
                                "trains changes its outputs every step); got frozen_trunk=False")
            if self.photometric > 0:
                problems.append(f"feature_cache={self.feature_cache!r} contradicts photometric={self.photometric}: "
                                "cached trunk outputs cannot be recoloured, blurred or compressed (use photometric=0, "
                                "or put the variation into the renders)")
            if not self.feature_cache:
                problems.append("feature_cache must be None, 'auto' or a folder; got ''")
        if self.pretrained_lr is not None:
            if self.pretrained_lr <= 0:
                problems.append(f"pretrained_lr must be > 0 or None; got {self.pretrained_lr}")
            if self.model.backbone_weights is None:
                problems.append(f"pretrained_lr={self.pretrained_lr} contradicts model.backbone_weights=None: "
                                "no parameter is pretrained")
            elif self.model.frozen_trunk:
                problems.append(f"pretrained_lr={self.pretrained_lr} contradicts model.frozen_trunk=True: "
                                "no pretrained parameter trains")
        return problems

    # ----------------------------------------------------------------- presets
    @classmethod
    def paper(cls) -> TrainConfig:
        """The paper's schedule: batch 32 over GPUs, SGD 0.01, ×0.1 at 30k and 35k of 40k."""
        return cls(model=ModelConfig.paper(), short_side=800, flip_prob=0.5, box_jitter=0.05, batch_size=32,
                   lr=0.01, momentum=0.9, weight_decay=1e-4, max_iters=40_000, lr_steps=(30_000, 35_000),
                   warmup_iters=1000, warmup_factor=1e-3, grad_clip_norm=None, num_workers=4,
                   checkpoint_every=2000, eval_every=5000, log_every=1)

    @classmethod
    def compact(cls) -> TrainConfig:
        """From scratch on a 2-core CPU: small batch, a few thousand steps, decays at 75 % / 90 %.

        AdamW (lr 1e-3): from random weights and a few thousand steps it fits far sooner than
        SGD (test/engine/test_overfit.py: SGD 0.02 after 100 steps still misses points by tens of px).
        """
        return cls(model=ModelConfig.compact(), short_side=None, flip_prob=0.5, box_jitter=0.05, batch_size=4,
                   optimizer="adamw", lr=1e-3, max_iters=3000, lr_steps=(2250, 2700), warmup_iters=200,
                   grad_clip_norm=10.0, checkpoint_every=250, eval_every=1000, log_every=1)

    @classmethod
    def lite(cls) -> TrainConfig:
        """The default model's network (ImageNet-pretrained EfficientNet-Lite0) on the compact schedule at 320×240.

        The consistency losses join at 40 % of the run rather than after the second decay: the
        paper's "after the second decay" is 5,000 of 40,000 iterations at lr/100; on a schedule
        25× shorter that left L_p and L_proj ~900 steps at lr ≤ 1e-5, so they act here
        over the same share of the run as L_pp has trained alone before them.
        """
        return cls(model=ModelConfig.lite(), short_side=240, flip_prob=0.5, box_jitter=0.05, photometric=0.8,
                   batch_size=4,
                   optimizer="adamw", lr=1e-3, max_iters=3000, lr_steps=(2250, 2700), warmup_iters=100,
                   grad_clip_norm=10.0, consistency_from=1200, checkpoint_every=50, eval_every=0, log_every=1)

    @classmethod
    def tiny(cls) -> TrainConfig:
        """Tests: the ModelConfig.tiny model, batch 2, a few dozen steps."""
        return cls(model=ModelConfig.tiny(), short_side=None, flip_prob=0.0, box_jitter=0.0, batch_size=2,
                   lr=0.01, max_iters=20, lr_steps=(15, 18), warmup_iters=0, grad_clip_norm=10.0,
                   checkpoint_every=10, eval_every=0, log_every=1)

    @classmethod
    def preset(cls, name: str) -> TrainConfig:
        if name not in PRESETS:
            raise ValueError(f"unknown preset {name!r}; choose one of {PRESETS}")
        return getattr(cls, name)()

    # ------------------------------------------------------------ derived values
    @property
    def consistency_iter(self) -> int:
        """First iteration (0-based) trained with L_p and L_proj."""
        if self.consistency_from is not None:
            return self.consistency_from
        return self.lr_steps[1] if len(self.lr_steps) >= 2 else self.max_iters

    def lr_at(self, iteration: int) -> float:
        """Learning rate of step ``iteration`` (0-based): linear warm-up, then ×lr_gamma per passed step."""
        factor = 1.0
        if iteration < self.warmup_iters:
            alpha = iteration / self.warmup_iters
            factor = self.warmup_factor * (1.0 - alpha) + alpha
        decays = sum(1 for s in self.lr_steps if iteration >= s)
        return self.lr * factor * self.lr_gamma**decays

    def with_iters(self, max_iters: int) -> TrainConfig:
        """A copy trained for ``max_iters`` steps, lr steps / warm-up / consistency start scaled alike."""
        if max_iters == self.max_iters:
            return self
        scale = max_iters / self.max_iters
        return dataclasses.replace(
            self, max_iters=max_iters, lr_steps=tuple(max(1, round(s * scale)) for s in self.lr_steps),
            warmup_iters=min(self.warmup_iters, max_iters // 4),
            consistency_from=None if self.consistency_from is None else round(self.consistency_from * scale),
            checkpoint_every=min(self.checkpoint_every, max_iters))

    # ------------------------------------------------------------------ (de)serialise
    def to_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["model"] = self.model.to_dict()
        out["lr_steps"] = list(self.lr_steps)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, base: TrainConfig | None = None, source: str = "config") -> TrainConfig:
        """``base`` (default: the defaults) with the keys of ``data`` replaced; ``model`` merges field-wise."""
        base = base or cls()
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{source}: unknown TrainConfig keys {unknown}; known: {sorted(known)}")
        merged = base.to_dict()
        for key, value in data.items():
            if key == "model":
                if not isinstance(value, dict):
                    raise ValueError(f"{source}: 'model' must be a mapping of ModelConfig fields; got {value!r}")
                value = upgrade_model_dict(value)  # a run or checkpoint of an older version
                loss = {**merged["model"].get("loss", {}), **value.get("loss", {})}
                merged["model"] = {**merged["model"], **value, "loss": loss}
            else:
                merged[key] = value
        try:
            merged["model"] = ModelConfig.from_dict(merged["model"])
            return cls(**merged)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: {err}") from err


def load_train_config(spec: str | Path) -> TrainConfig:
    """A preset name (``paper``, ``compact``, ``tiny``) or a YAML/JSON file of overrides (see module doc)."""
    if str(spec) in PRESETS:
        return TrainConfig.preset(str(spec))
    path = Path(spec)
    if not path.is_file():
        raise FileNotFoundError(f"config {spec!r} is neither a preset {PRESETS} nor an existing file")
    text = path.read_text()
    if path.suffix.lower() == ".json":
        data = json.loads(text)
    else:
        import yaml

        data = yaml.safe_load(text) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a config file must hold a mapping; got {type(data).__name__}")
    data = dict(data)
    base = TrainConfig.preset(data.pop("preset", "compact"))
    return TrainConfig.from_dict(data, base=base, source=str(path))

"""Training engine: configs, the training loop (single process or torchrun DDP), checkpoints.

The trainer and the CLI are imported from their modules (``engine.trainer``, ``engine.cli``);
this package exports the light-weight parts.
"""
from ..checkpoint import (
    FORMAT_VERSION, CheckpointError, CheckpointMeta, load_checkpoint, load_model, make_provenance, read_metadata,
    save_checkpoint,
)
from .config import PRESETS, TrainConfig, load_train_config

__all__ = [name for name in dir() if not name.startswith("_")]

"""Model checkpoints: one ``.safetensors`` file, weights plus JSON metadata, never a pickle.

Layout (format version ``"perspectivenet-1"``, see docs/design.md "Checkpoint format"): the tensors
are the model's ``state_dict()``; the safetensors header metadata (``dict[str, str]``) holds

===================  ==================================================================
key                  value
===================  ==================================================================
``format``           ``"perspectivenet-1"``
``config``           the model config, JSON (``ModelConfig.to_dict()``)
``class_names``      JSON list of the C class names, in model-label order (label i+1)
``class_mean_sizes`` JSON (C, 3) list of mean extents (dx, dy, dz) in metres
``provenance``       JSON object: git commit, data, iterations, date, device, wall time…
===================  ==================================================================

Loading reads the header through safetensors (``safe_open(...).metadata()``) before the
tensors, so every problem — missing, truncated, not safetensors, no metadata, another format
version, tensors that do not fit the config — is a :class:`CheckpointError` naming the file.
"""
from __future__ import annotations

import datetime
import json
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file
from torch import Tensor, nn

if TYPE_CHECKING:  # the model package imports nothing from here
    from .model.config import ModelConfig
    from .model.perspectivenet import PerspectiveNet

FORMAT_VERSION = "perspectivenet-1"
#: Metadata keys every checkpoint carries.
REQUIRED_KEYS = ("format", "config", "class_names", "class_mean_sizes", "provenance")


class CheckpointError(ValueError):
    """A checkpoint file that cannot be used; the message names the file and the problem."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


@dataclass
class CheckpointMeta:
    """What a checkpoint says about itself (everything but the weights)."""

    path: Path  # the file it was read from
    format_version: str  # "perspectivenet-1"
    config: dict[str, Any]  # ModelConfig.to_dict()
    class_names: list[str]  # C names; model label i + 1 is class_names[i]
    class_mean_sizes: np.ndarray  # (C, 3) float64 mean extents (dx, dy, dz), metres
    provenance: dict[str, Any] = field(default_factory=dict)  # commit, data, iterations, date, ...

    def model_config(self) -> ModelConfig:
        """The config as a ``ModelConfig`` (``CheckpointError`` if it does not parse)."""
        from .model.config import ModelConfig

        try:
            return ModelConfig.from_dict(self.config)
        except (TypeError, ValueError, KeyError) as err:
            raise CheckpointError(self.path, f"metadata 'config' is not a valid ModelConfig: {err}") from err


def git_commit() -> str | None:
    """The repository's HEAD commit (with ``-dirty`` if modified), or None outside a checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=40"],
            cwd=here, capture_output=True, text=True, timeout=10, check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None


def make_provenance(**fields: Any) -> dict[str, Any]:
    """Provenance for a checkpoint: ``fields`` (data, iterations, device, wall_time_s, …)
    plus the git commit, the UTC date and the torch / package versions.
    """
    from . import __version__

    base = {
        "git_commit": git_commit(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "torch": torch.__version__,
        "perspectivenet_core": __version__,
    }
    base.update(fields)
    return base


_FILE_MODE = 0o666


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_save(tensors: dict[str, Tensor], metadata: dict[str, str], path: str | Path) -> Path:
    """``save_file`` into a temporary file beside ``path``, then rename: a crash mid-write
    never leaves a truncated file under the final name.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        save_file(tensors, tmp, metadata=metadata)
        os.chmod(tmp, _FILE_MODE & ~_umask())  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _cpu_tensors(state: dict[str, Tensor]) -> dict[str, Tensor]:
    # clone: safetensors refuses tensors sharing storage (tied or viewed parameters).
    return {k: v.detach().to("cpu").contiguous().clone() for k, v in state.items()}


def save_checkpoint(
    path: str | Path,
    model: nn.Module,
    *,
    config: ModelConfig | dict[str, Any],
    class_names: list[str] | tuple[str, ...],
    provenance: dict[str, Any],
    class_mean_sizes: np.ndarray | Tensor | None = None,
) -> Path:
    """Write ``model``'s weights and metadata to one safetensors file.

    Args:
        path: destination (parent folders are created; written atomically).
        model: any module; its ``state_dict()`` is stored (unwrap DDP first).
        config: the model config (``ModelConfig`` or its ``to_dict()``).
        class_names: C names, model label i + 1 ↔ ``class_names[i]``.
        provenance: JSON-serialisable facts about training (see :func:`make_provenance`).
        class_mean_sizes: (C, 3) metres; default ``model.class_mean_sizes``.

    Returns:
        The path written.
    """
    config_dict = config if isinstance(config, dict) else config.to_dict()
    if class_mean_sizes is None:
        class_mean_sizes = getattr(model, "class_mean_sizes", None)
        if class_mean_sizes is None:
            raise ValueError("save_checkpoint: class_mean_sizes not given and the model has no class_mean_sizes buffer")
    sizes = np.asarray(torch.as_tensor(class_mean_sizes).detach().cpu(), dtype=np.float64)
    if sizes.shape != (len(class_names), 3):
        raise ValueError(f"class_mean_sizes must have shape ({len(class_names)}, 3) for {len(class_names)} "
                         f"class names; got {sizes.shape}")
    metadata = {
        "format": FORMAT_VERSION,
        "config": json.dumps(config_dict, sort_keys=True),
        "class_names": json.dumps(list(class_names)),
        "class_mean_sizes": json.dumps(sizes.tolist()),
        "provenance": json.dumps(provenance, sort_keys=True, default=str),
    }
    return atomic_save(_cpu_tensors(model.state_dict()), metadata, path)


#: safetensors' header errors (the text after "Error while deserializing header: ", matched by prefix,
#: first match wins) → the problem stated in the CheckpointError; anything else: "not a safetensors file".
_BAD_LENGTH = "not a safetensors file (or truncated): header length does not fit a file of {size} bytes"
_HEADER_PROBLEMS = (
    ("header too small", "not a safetensors file: only {size} bytes"),
    ("invalid header length", _BAD_LENGTH),
    ("header too large", _BAD_LENGTH),
    ("invalid json in header: invalid type", "not a safetensors file: header is not a JSON object ({error})"),
    ("invalid json", "not a safetensors file: header is not JSON ({error})"),
    ("invalid utf-8", "not a safetensors file: header is not JSON ({error})"),
    ("invalid start", "not a safetensors file: header is not a JSON object ({error})"),
    ("incomplete metadata", "truncated: the header's tensors need more data than the file's {size} bytes"),
    ("invalid offset", "truncated or corrupt: {error}"),
)


def read_file_metadata(path: str | Path) -> dict[str, str]:
    """The ``dict[str, str]`` metadata of a safetensors file (empty if it has none), tensors not read.

    safetensors checks the header (length, JSON, tensor offsets against the file size);
    its errors become a ``CheckpointError`` naming the file and the problem.
    """
    path = Path(path)
    try:
        with safe_open(str(path), "pt") as f:
            return dict(f.metadata() or {})
    except FileNotFoundError:
        raise CheckpointError(path, "no such file") from None
    except OSError as err:
        raise CheckpointError(path, "not a file (a directory)" if path.is_dir() else f"cannot read: {err}") from err
    except SafetensorError as err:
        error = str(err).removeprefix("Error while deserializing header: ")
        size = path.stat().st_size
        problem = next((text for key, text in _HEADER_PROBLEMS if error.lower().startswith(key)),
                       "not a safetensors file: {error}")
        raise CheckpointError(path, problem.format(size=size, error=error)) from err


def read_metadata(path: str | Path) -> CheckpointMeta:
    """The metadata of a PerspectiveNet checkpoint (weights not read)."""
    path = Path(path)
    meta = read_file_metadata(path)
    if not meta:
        raise CheckpointError(path, "safetensors file without metadata: not a PerspectiveNet checkpoint")
    missing = [k for k in REQUIRED_KEYS if k not in meta]
    if missing:
        raise CheckpointError(path, f"not a PerspectiveNet checkpoint: metadata lacks {missing} "
                                    f"(has {sorted(meta)})")
    if meta["format"] != FORMAT_VERSION:
        raise CheckpointError(path, f"format version {meta['format']!r}; this code reads {FORMAT_VERSION!r}")
    parsed: dict[str, Any] = {}
    for key in REQUIRED_KEYS[1:]:
        try:
            parsed[key] = json.loads(meta[key])
        except json.JSONDecodeError as err:
            raise CheckpointError(path, f"metadata {key!r} is not valid JSON: {err}") from err
    names = parsed["class_names"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise CheckpointError(path, f"metadata 'class_names' must be a list of strings; got {names!r:.200}")
    sizes = np.asarray(parsed["class_mean_sizes"], dtype=np.float64)
    if sizes.shape != (len(names), 3):
        raise CheckpointError(path, f"metadata 'class_mean_sizes' has shape {sizes.shape}; "
                                    f"expected ({len(names)}, 3) for {len(names)} classes")
    if not isinstance(parsed["config"], dict):
        raise CheckpointError(path, "metadata 'config' must be a JSON object")
    return CheckpointMeta(path=path, format_version=meta["format"], config=parsed["config"],
                          class_names=names, class_mean_sizes=sizes, provenance=parsed["provenance"])


def load_checkpoint(path: str | Path) -> tuple[dict[str, Tensor], CheckpointMeta]:
    """Read weights (on CPU) and metadata; never unpickles.

    Returns:
        ``(state_dict, meta)``.
    """
    meta = read_metadata(path)
    try:
        state = load_file(str(path), device="cpu")
    except (SafetensorError, OSError, ValueError) as err:
        raise CheckpointError(path, f"cannot read tensors: {err}") from err
    return state, meta


def load_model(path: str | Path, device: str | torch.device = "cpu") -> tuple[PerspectiveNet, CheckpointMeta]:
    """Build the model from the checkpoint's config and load its weights strictly.

    Returns:
        ``(model in eval mode on device, meta)``.
    """
    from .model.perspectivenet import build_model

    state, meta = load_checkpoint(path)
    cfg = meta.model_config()
    try:
        # The weights come from the file: the trunk's training-time initialisation file
        # (cfg.backbone_weights) is not read and need not exist here.
        model = build_model(cfg, torch.as_tensor(meta.class_mean_sizes, dtype=torch.float32),
                            load_backbone_weights=False)
    except (TypeError, ValueError) as err:
        raise CheckpointError(path, f"cannot build a model from the metadata's config: {err}") from err
    load_state_strict(model, state, path)
    return model.to(device).eval(), meta


def load_state_strict(model: nn.Module, state: dict[str, Tensor], path: str | Path) -> None:
    """``model.load_state_dict(state, strict=True)`` with shape checks; ``CheckpointError`` listing
    missing, unexpected and mis-shaped tensors.
    """
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    shapes = [f"{k}: file {tuple(state[k].shape)} vs model {tuple(own[k].shape)}"
              for k in sorted(set(own) & set(state)) if state[k].shape != own[k].shape]
    if missing or unexpected or shapes:
        parts = []
        for label, items in (("missing", missing), ("unexpected", unexpected), ("shape mismatch", shapes)):
            if items:
                more = f" … (+{len(items) - 5})" if len(items) > 5 else ""
                parts.append(f"{label} {len(items)}: {', '.join(items[:5])}{more}")
        raise CheckpointError(path, "tensors do not match the config: " + "; ".join(parts))
    model.load_state_dict(state, strict=True)

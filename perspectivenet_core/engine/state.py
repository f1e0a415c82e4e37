"""Training state on disk without pickle: nested Python data → safetensors tensors + JSON.

The optimizer's ``state_dict()``, RNG states and counters are nested dicts / lists /
tuples of numbers, strings and tensors. :func:`encode` walks such a structure, moves
every tensor (and numpy array) into a flat ``{name: Tensor}`` dict and leaves a JSON
marker in its place; :func:`decode` reverses it exactly (int dict keys, tuples and
dtypes included). :func:`save_state` / :func:`load_state` put the tensors in a
safetensors file and the JSON skeleton in its metadata.
"""
from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file
from torch import Tensor

from ..checkpoint import CheckpointError, atomic_save, read_file_metadata

STATE_FORMAT = "perspectivenet-train-state-1"
_TENSOR, _NDARRAY, _TUPLE, _ITEMS = "__tensor__", "__ndarray__", "__tuple__", "__items__"


def encode(obj: Any, tensors: dict[str, Tensor], prefix: str = "s") -> Any:
    """JSON-able skeleton of ``obj``; tensors and arrays go into ``tensors`` under unique names."""
    if isinstance(obj, Tensor):
        name = f"{prefix}#{len(tensors)}"
        tensors[name] = obj.detach().to("cpu").contiguous().clone()
        return {_TENSOR: name}
    if isinstance(obj, np.ndarray):
        name = f"{prefix}#{len(tensors)}"
        tensors[name] = torch.from_numpy(np.ascontiguousarray(obj).copy())
        return {_NDARRAY: name}
    if isinstance(obj, dict):
        return {_ITEMS: [[encode(k, tensors, prefix), encode(v, tensors, f"{prefix}.{k}")] for k, v in obj.items()]}
    if isinstance(obj, tuple):
        return {_TUPLE: [encode(v, tensors, f"{prefix}.{i}") for i, v in enumerate(obj)]}
    if isinstance(obj, list):
        return [encode(v, tensors, f"{prefix}.{i}") for i, v in enumerate(obj)]
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot store a {type(obj).__name__} in the training state at {prefix!r}")


def decode(skeleton: Any, tensors: dict[str, Tensor]) -> Any:
    """Inverse of :func:`encode`."""
    if isinstance(skeleton, list):
        return [decode(v, tensors) for v in skeleton]
    if isinstance(skeleton, dict):
        if _TENSOR in skeleton:
            return tensors[skeleton[_TENSOR]]
        if _NDARRAY in skeleton:
            return tensors[skeleton[_NDARRAY]].numpy()
        if _TUPLE in skeleton:
            return tuple(decode(v, tensors) for v in skeleton[_TUPLE])
        if _ITEMS in skeleton:
            return {decode(k, tensors): decode(v, tensors) for k, v in skeleton[_ITEMS]}
        raise ValueError(f"unknown marker in training state: {sorted(skeleton)}")
    return skeleton


def save_state(path: str | Path, state: dict[str, Any]) -> Path:
    """Write a nested state (see :func:`encode`) to one safetensors file, atomically."""
    tensors: dict[str, Tensor] = {}
    skeleton = encode(state, tensors)
    if not tensors:  # safetensors needs at least a header; an empty dict is fine, keep it explicit
        tensors["_empty"] = torch.zeros(0)
    return atomic_save(tensors, {"format": STATE_FORMAT, "state": json.dumps(skeleton)}, path)


def load_state(path: str | Path) -> dict[str, Any]:
    """Read a state written by :func:`save_state`; ``CheckpointError`` naming the file otherwise."""
    meta = read_file_metadata(path)
    if meta.get("format") != STATE_FORMAT:
        raise CheckpointError(path, f"not a training-state file (format {meta.get('format')!r}, "
                                    f"expected {STATE_FORMAT!r})")
    try:
        tensors = load_file(str(path), device="cpu")
        return decode(json.loads(meta["state"]), tensors)
    except (SafetensorError, OSError, KeyError, ValueError) as err:
        raise CheckpointError(path, f"corrupt training state: {err}") from err


def rng_state() -> dict[str, Any]:
    """The torch (CPU and CUDA), numpy and Python RNG states."""
    state: dict[str, Any] = {
        "torch": torch.get_rng_state(),
        "numpy": np.random.get_state(),
        "python": random.getstate(),
    }
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`rng_state` captured."""
    torch.set_rng_state(state["torch"])
    kind, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((kind, np.asarray(keys, dtype=np.uint32), pos, has_gauss, gauss))
    version, internal, gauss_next = state["python"]
    random.setstate((version, tuple(internal), gauss_next))
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(list(state["cuda"]))

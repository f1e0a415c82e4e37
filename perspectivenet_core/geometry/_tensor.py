"""Tensor/array plumbing shared by the geometry functions.

Every public geometry function is written once, in torch. ``numpy_io`` lets the
same function take numpy arrays (or Python floats): inputs become float64 tensors
and the outputs go back to numpy, so the numpy entry points agree with the torch
results by construction.
"""
from __future__ import annotations

import functools
from typing import Any, Callable

import numpy as np
import torch
from torch import Tensor

#: Smallest magnitude used to keep divisions and square roots finite.
EPS = 1e-9


def numpy_io(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Let a torch geometry function accept and return numpy arrays.

    If any positional or keyword argument is an ``np.ndarray``, every array and
    float argument is converted to a float64 tensor and every tensor in the result
    (also inside tuples) is converted back to ``np.ndarray``.
    """

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if not any(isinstance(a, np.ndarray) for a in (*args, *kwargs.values())):
            return fn(*args, **kwargs)

        def conv(a):
            return torch.as_tensor(_positive_strides(a), dtype=torch.float64) if isinstance(a, np.ndarray) else a

        out = fn(*[conv(a) for a in args], **{k: conv(v) for k, v in kwargs.items()})
        return _to_numpy(out)

    return wrapper


def _positive_strides(a: np.ndarray) -> np.ndarray:
    """``a``, copied if it is a view with negative strides (``a[::-1]``), which torch cannot wrap."""
    return a.copy() if any(s < 0 for s in a.strides) else a


def _to_numpy(out: Any) -> Any:
    if isinstance(out, Tensor):
        return out.detach().cpu().numpy()
    if isinstance(out, tuple):
        return tuple(_to_numpy(o) for o in out)
    return out


def as_tensor(x: Tensor | float, like: Tensor) -> Tensor:
    """``x`` as a tensor with the dtype and device of ``like`` (no copy if it already is)."""
    return torch.as_tensor(x, dtype=like.dtype, device=like.device)


def check_last_dims(x: Tensor, shape: tuple[int, ...], name: str) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``x`` ends in ``shape``."""
    if tuple(x.shape[x.dim() - len(shape):]) != shape or x.dim() < len(shape):
        raise ValueError(f"Expected {name} to have shape (..., {', '.join(map(str, shape))}); got {tuple(x.shape)}")


def float_pair(a: Tensor | float, b: Tensor | float) -> tuple[Tensor, Tensor]:
    """Two angles as floating tensors of one dtype and device (tensors win over floats)."""
    ref = next((x for x in (a, b) if isinstance(x, Tensor) and x.is_floating_point()), None)
    if ref is None:
        ref = torch.zeros((), dtype=torch.get_default_dtype())
    return as_tensor(a, ref), as_tensor(b, ref)

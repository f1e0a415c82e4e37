"""Test helpers for data (like ``torch.testing``): compare deserialised messages as values, not as bytes.

Floating-point results differ in their last bits between CPUs (NumPy and PyTorch pick AVX-512,
AVX2 or plain kernels at run time, and each rounds its own way), so a file regenerated on another
machine cannot be compared with a shipped one byte for byte. :func:`message_differences` walks two
messages field by field (rosbags' message classes are dataclasses) and compares floats within a
tolerance that says what matters, everything else (strings, integers, image bytes) exactly.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

#: Default absolute tolerance on float fields: 1e-9 of a metre (or a pixel) is far below anything
#: a consumer sees, and far above the 1e-16..1e-15 that kernel choice moves marker coordinates by.
FLOAT_ATOL = 1e-9


def message_differences(a: Any, b: Any, *, atol: float = FLOAT_ATOL, path: str = "msg") -> list[str]:
    """The fields where two deserialised messages differ, as ``"path: a != b"`` lines (empty: equal).

    Args:
        a, b: messages (dataclasses, as rosbags deserialises them), or their fields: lists, tuples,
            numpy arrays, scalars, strings.
        atol: largest absolute difference allowed between two float values (float fields and float
            arrays); integer, boolean, string and byte fields must be equal.
        path: the name of ``a`` and ``b`` in the returned lines.

    Returns:
        One line per differing field (for an array, one line with the largest difference).

    >>> from types import SimpleNamespace
    >>> message_differences([1.0, "x"], [1.0 + 1e-12, "x"])
    []
    >>> message_differences([1.0, "x"], [1.1, "y"])
    ['msg[0]: 1.0 != 1.1', "msg[1]: 'x' != 'y'"]
    """
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a).__name__ != type(b).__name__:  # each bag reader builds its own classes
            return [f"{path}: type {type(a).__name__} != {type(b).__name__}"]
        out: list[str] = []
        for field in dataclasses.fields(a):
            out += message_differences(getattr(a, field.name), getattr(b, field.name), atol=atol,
                                       path=f"{path}.{field.name}")
        return out
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return _array_differences(np.asarray(a), np.asarray(b), atol, path)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        out = []
        for i, (x, y) in enumerate(zip(a, b)):
            out += message_differences(x, y, atol=atol, path=f"{path}[{i}]")
        return out
    if isinstance(a, float) or isinstance(b, float):
        same = isinstance(b, (int, float)) and isinstance(a, (int, float)) and abs(a - b) <= atol
        return [] if same or (a != a and b != b) else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def _array_differences(a: np.ndarray, b: np.ndarray, atol: float, path: str) -> list[str]:
    if a.shape != b.shape:
        return [f"{path}: shape {a.shape} != {b.shape}"]
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        if a.dtype.kind != b.dtype.kind:
            return [f"{path}: dtype {a.dtype} != {b.dtype}"]
        close = np.isclose(a, b, rtol=0.0, atol=atol, equal_nan=True)
        if close.all():
            return []
        worst = np.abs(a.astype(np.float64) - b.astype(np.float64))
        i = np.unravel_index(np.nanargmax(np.where(close, 0.0, worst)), a.shape)
        return [f"{path}: {int((~close).sum())} of {a.size} values differ by more than {atol:g} "
                f"(largest at {tuple(int(k) for k in i)}: {a[i]!r} != {b[i]!r})"]
    if a.dtype != b.dtype or not np.array_equal(a, b):
        n = int((a != b).sum()) if a.dtype == b.dtype else a.size
        return [f"{path}: {n} of {a.size} values differ (dtype {a.dtype} / {b.dtype})"]
    return []


#: Decoded pixels of two renders of one scene (uint8 levels): the mean absolute difference allowed, and the
#: fraction of pixel values allowed to differ by more than ``PIXEL_BIG``. NumPy's baseline kernels move a
#: SynthRooms render (measured on the sample bag's first frames: mean 0.09-0.11 levels, 5 % of values by
#: one or a few levels, 0.07-0.08 % by more than 8 where an edge pixel flips); PyTorch's do not.
PIXEL_MEAN_TOL, PIXEL_BIG, PIXEL_BIG_FRACTION = 0.5, 8, 0.005


def compressed_image_differences(a: Any, b: Any, *, path: str = "msg", mean_tol: float = PIXEL_MEAN_TOL,
                                 big: int = PIXEL_BIG, big_fraction: float = PIXEL_BIG_FRACTION) -> list[str]:
    """:func:`message_differences` of two ``sensor_msgs/CompressedImage`` with their pictures compared as pixels.

    The JPEG bytes of a re-rendered frame differ as soon as one pixel does, so ``data`` is decoded and
    compared within ``mean_tol`` (mean absolute difference, levels) and ``big_fraction`` (share of values
    more than ``big`` levels apart); the header and format must be equal.
    """
    import cv2

    out = message_differences(dataclasses.replace(a, data=np.zeros(0, np.uint8)),
                              dataclasses.replace(b, data=np.zeros(0, np.uint8)), path=path)
    x, y = (cv2.imdecode(np.asarray(m.data, np.uint8), cv2.IMREAD_UNCHANGED) for m in (a, b))
    if x is None or y is None or x.shape != y.shape:
        return out + [f"{path}.data: decodes to {None if x is None else x.shape} / {None if y is None else y.shape}"]
    d = np.abs(x.astype(np.int16) - y.astype(np.int16))
    if d.mean() > mean_tol or (d > big).mean() > big_fraction:
        out.append(f"{path}.data: pixels differ by {d.mean():.3f} levels on average, {100 * (d > big).mean():.3f} % "
                   f"by more than {big} (allowed {mean_tol}, {100 * big_fraction:g} %)")
    return out

"""Typed access to fields of a parsed JSON record, with errors naming file, record and field."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

_MISSING = object()


class DatasetFormatError(ValueError):
    """A data set file is malformed; the message names the file, the record and the field."""


def read_json(path: Path, error: type[ValueError] | None = None) -> Any:
    """Parse the JSON file ``path``; a missing or malformed file raises ``error`` naming it."""
    error = error or DatasetFormatError
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise error(f"{path}: not valid JSON ({e})") from None


class FieldReader:
    """Reads fields of one JSON object (``entry``) found in ``path`` at ``where``.

    Every accessor raises :class:`DatasetFormatError` ``"<path>: <where>: field 'k' …"``
    when the field is missing (and no default is given), has the wrong type or shape,
    or holds NaN / infinity.
    """

    def __init__(self, path: str | Path, where: str, entry: Any):
        self.path, self.where, self.entry = Path(path), where, entry
        if not isinstance(entry, dict):
            self.fail(f"is a {type(entry).__name__}, expected an object")

    def fail(self, problem: str, key: str | None = None) -> None:
        field = f"field {key!r} " if key is not None else ""
        raise DatasetFormatError(f"{self.path}: {self.where}: {field}{problem}")

    def _get(self, key: str, default: Any) -> Any:
        if key in self.entry:
            return self.entry[key]
        if default is _MISSING:
            self.fail("is missing", key)
        return default

    def list(self, key: str) -> list:
        value = self._get(key, _MISSING)
        if not isinstance(value, list):
            self.fail(f"must be a list; got {type(value).__name__}", key)
        return value

    def str(self, key: str, default: Any = _MISSING) -> str:
        value = self._get(key, default)
        if not isinstance(value, str):
            self.fail(f"must be a string; got {value!r:.60}", key)
        return value

    def int(self, key: str, default: Any = _MISSING) -> int:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value or (
            isinstance(value, float) and not value.is_integer()
        ):
            self.fail(f"must be an integer; got {value!r:.60}", key)
        return int(value)

    def float(self, key: str, default: Any = _MISSING) -> float:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            self.fail(f"must be a finite number; got {value!r:.60}", key)
        return float(value)

    def bool(self, key: str, default: Any = _MISSING) -> bool:
        value = self._get(key, default)
        if isinstance(value, bool):
            return value
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        self.fail(f"must be true/false; got {value!r:.60}", key)
        raise AssertionError  # unreachable: fail raises

    def array(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        value = self._get(key, _MISSING)
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            self.fail(f"must be a numeric array of shape {shape}; got {value!r:.60}", key)
        if a.shape != shape:
            self.fail(f"must have shape {shape}; got {a.shape}", key)
        if not np.isfinite(a).all():
            self.fail(f"contains NaN or infinity: {a.tolist()!r:.80}", key)
        return a

    def try_array(self, key: str, shape: tuple[int, ...]) -> np.ndarray | None:
        """Like :meth:`array`, but ``None`` instead of an error (for fields allowed to be junk)."""
        try:
            return self.array(key, shape)
        except DatasetFormatError:
            return None

"""SynthRooms: procedural indoor scenes with exact 3D ground truth (see scene.py).

Attributes load lazily (PEP 562), so ``perspectivenet-synth`` can reject bad
arguments without importing torch.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .config import SynthConfig
    from .scene import Scene, build_scene, generate, generate_scene

_EXPORTS = {"SynthConfig": ".config", "Scene": ".scene", "build_scene": ".scene", "generate": ".scene",
            "generate_scene": ".scene"}
__all__ = list(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(_EXPORTS[name], __name__), name)

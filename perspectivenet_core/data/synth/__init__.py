"""SynthRooms: procedural indoor scenes with exact 3D ground truth (see scene.py)."""
from .config import SynthConfig
from .scene import Scene, build_scene, generate, generate_scene

__all__ = ["SynthConfig", "Scene", "build_scene", "generate", "generate_scene"]

"""The DDS set-up raw camera frames need: the shipped Fast DDS profile, and when it applies.

Fast DDS (Jazzy's default RMW) loses most raw 640×480 frames between two processes at the
default best-effort QoS: the sender's shared-memory segment (512 KB) is smaller than a frame
(see the comment in ``fastdds_large_frames.xml``). The shipped profile gives it 64 MB.
:func:`use_large_frame_profile` points Fast DDS at it, unless the user already chose a profile,
a transport set or another RMW; it must run before ``rclpy.init`` (Fast DDS reads the variable
when the process creates its first participant). The camera driver's process needs the same
variable (docs/ros.md says how).
"""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import MutableMapping

PROFILE_NAME = "fastdds_large_frames.xml"
#: The variable Fast DDS 2.x (Jazzy) reads, and the name Fast DDS 3 reads.
PROFILE_VARIABLE, PROFILE_VARIABLE_V3 = "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"
#: Fast DDS loads these from the working directory when no variable is set.
WORKING_DIR_PROFILES = ("DEFAULT_FASTRTPS_PROFILES.xml", "DEFAULT_FASTDDS_PROFILES.xml")
FASTDDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


def profile_path() -> Path:
    """The shipped profile (package data; colcon also installs it as ``share/perspectivenet_ros/config/``)."""
    return Path(str(resources.files(__package__) / PROFILE_NAME))


def use_large_frame_profile(environ: MutableMapping[str, str] | None = None, cwd: Path | None = None) -> str | None:
    """Set ``FASTRTPS_DEFAULT_PROFILES_FILE`` to :func:`profile_path` unless the user configured DDS.

    Left alone when: the RMW is not Fast DDS, either profile variable is set,
    ``FASTDDS_BUILTIN_TRANSPORTS`` is set, or a default profile file is in the working directory.

    Returns:
        The path it set, or None when it left the environment as it was.
    """
    env = os.environ if environ is None else environ
    folder = Path.cwd() if cwd is None else cwd
    if env.get("RMW_IMPLEMENTATION", FASTDDS_RMWS[0]) not in FASTDDS_RMWS:
        return None
    if env.get(PROFILE_VARIABLE) or env.get(PROFILE_VARIABLE_V3) or env.get("FASTDDS_BUILTIN_TRANSPORTS"):
        return None
    if any((folder / name).is_file() for name in WORKING_DIR_PROFILES):
        return None
    path = str(profile_path())
    env[PROFILE_VARIABLE] = path
    return path

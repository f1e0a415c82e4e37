"""interfaces/vision_msgs: the venv route's copy of the vision_msgs 4.1.1 interface, which colcon never builds.

A user's workspace must use the system's ros-jazzy-vision-msgs, never an overlay of this copy: colcon looks for
packages below other packages too, so interfaces/vision_msgs/COLCON_IGNORE is what keeps it out.
"""
from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
INTERFACE = REPO / "interfaces" / "vision_msgs"
#: The message types of vision_msgs 4.1.1.
MESSAGES = ("BoundingBox2D", "BoundingBox2DArray", "BoundingBox3D", "BoundingBox3DArray", "Classification",
            "Detection2D", "Detection2DArray", "Detection3D", "Detection3DArray", "LabelInfo", "ObjectHypothesis",
            "ObjectHypothesisWithPose", "Point2D", "Pose2D", "VisionClass", "VisionInfo")


def _colcon_list(cwd: Path, *args: str) -> list[str]:
    pytest.importorskip("colcon_core", reason="colcon is not installed (requirements-test.txt has it)")
    result = subprocess.run([sys.executable, "-m", "colcon", "--log-base", "/dev/null", "list", "--names-only",
                             *args], cwd=cwd, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout.split()


def test_colcon_finds_only_perspectivenet_ros(tmp_path):
    """The checkout as a workspace's src/perspectivenet_ros, the checkout itself, and the interface folder."""
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "perspectivenet_ros").symlink_to(REPO, target_is_directory=True)
    assert _colcon_list(tmp_path) == ["perspectivenet_ros"]
    assert _colcon_list(REPO) == ["perspectivenet_ros"]
    assert _colcon_list(REPO, "--base-paths", str(INTERFACE)) == []
    assert (INTERFACE / "COLCON_IGNORE").is_file()


def test_the_interface_package_is_vision_msgs_4_1_1():
    root = ET.parse(INTERFACE / "package.xml").getroot()
    assert (root.findtext("name"), root.findtext("version"), root.findtext("license")) == \
        ("vision_msgs", "4.1.1", "Apache-2.0")
    listed = re.findall(r"msg/(\w+)\.msg", (INTERFACE / "CMakeLists.txt").read_text())
    assert sorted(listed) == sorted(MESSAGES) == sorted(p.stem for p in (INTERFACE / "msg").glob("*.msg"))
    for name in MESSAGES:
        first = (INTERFACE / "msg" / f"{name}.msg").read_text().splitlines()[0]
        assert first.startswith("# Mirrors the interface of vision_msgs 4.1.1"), name

"""launch/detector.launch.py: its structure, read without the ``launch`` package (not on PyPI).

Checked once against the real jazzy ``launch`` / ``launch_ros`` in a scratch environment
(defaults resolve to the installed config/detector.yaml, remappings and the lifecycle switch
apply); here the file's syntax tree must keep what that check relied on.
"""
from __future__ import annotations

import ast
from pathlib import Path

LAUNCH = Path(__file__).resolve().parents[2] / "launch" / "detector.launch.py"


def _tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def _calls(tree: ast.Module, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == name]


def _constants(node: ast.AST) -> list:
    return [n.value for n in ast.walk(node) if isinstance(n, ast.Constant)]


def test_the_launch_file_declares_its_arguments_and_both_nodes():
    tree = _tree()
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description" for n in tree.body)
    inputs = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "INPUTS")
    assert ast.literal_eval(inputs.value) == (("image", "/camera/image_raw"), ("camera_info", "/camera/camera_info"),
                                              ("imu", "/imu/data"))  # docs/design.md's topics
    declared = {c.args[0].value for c in _calls(tree, "DeclareLaunchArgument") if c.args and
                isinstance(c.args[0], ast.Constant)}
    assert declared == {"params_file", "namespace", "lifecycle", "dds_profile"}  # + one per input, in a loop
    executables = {kw.value.value for c in _calls(tree, "Node") + _calls(tree, "LifecycleNode")
                   for kw in c.keywords if kw.arg == "executable"}
    assert executables == {"detector", "detector_lifecycle"}
    conditions = {kw.value.func.id for c in _calls(tree, "Node") + _calls(tree, "LifecycleNode")
                  for kw in c.keywords if kw.arg == "condition"}
    assert conditions == {"IfCondition", "UnlessCondition"}  # exactly one of the two starts
    assert "detector.yaml" in _constants(tree) and "perspectivenet" in _constants(tree)
    # compressed:=true subscribes image/compressed: remapped beside the image topic, as image_transport names it
    compressed = [t for t in ast.walk(tree) if isinstance(t, ast.Tuple) and t.elts
                  and isinstance(t.elts[0], ast.Constant) and t.elts[0].value == "image/compressed"]
    assert len(compressed) == 1 and "/compressed" in _constants(compressed[0])
    from perspectivenet_ros.dds import PROFILE_NAME, PROFILE_VARIABLE

    profile = next(n for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "PROFILE_VARIABLE")
    assert ast.literal_eval(profile.value) == PROFILE_VARIABLE and PROFILE_NAME in _constants(tree)
    setenv = _calls(tree, "SetEnvironmentVariable")
    assert len(setenv) == 1 and setenv[0].args[0].id == "PROFILE_VARIABLE"  # before the nodes start:
    body = next(n for n in ast.walk(tree) if isinstance(n, ast.Return)).value.args[0].elts
    kinds = [getattr(getattr(e, "func", None), "id", None) for e in body]
    assert kinds.index("SetEnvironmentVariable") < kinds.index("Node")


def test_the_console_scripts_the_launch_file_starts_exist():
    import re

    setup = (LAUNCH.parents[1] / "setup.py").read_text()
    scripts = set(re.findall(r'"(\S+) = perspectivenet_ros\.', setup))
    assert {"detector", "detector_lifecycle"} <= scripts
    assert 'glob("launch/*.launch.py")' in setup  # installed to share/perspectivenet_ros/launch
    assert '[f"{PACKAGE_NAME}/fastdds_large_frames.xml"]' in setup  # ... and the profile to .../config

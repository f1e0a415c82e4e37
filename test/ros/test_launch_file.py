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


def _keyword(call: ast.Call, name: str) -> ast.expr | None:
    return next((kw.value for kw in call.keywords if kw.arg == name), None)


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
    assert declared == {"params_file", "namespace", "lifecycle", "rviz", "dds_profile"}  # + one per input, in a loop
    detectors = [c for c in _calls(tree, "Node") + _calls(tree, "LifecycleNode") if _keyword(c, "package") is None]
    executables = {_keyword(c, "executable").value for c in detectors}
    assert executables == {"detector", "detector_lifecycle"}  # package=PACKAGE, through **common
    conditions = {_keyword(c, "condition").func.id for c in detectors}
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


def test_rviz_true_also_starts_rviz2_with_the_installed_view():
    tree = _tree()
    rviz = [c for c in _calls(tree, "Node") if isinstance(_keyword(c, "package"), ast.Constant)
            and _keyword(c, "package").value == "rviz2"]
    assert len(rviz) == 1, "one rviz2 Node"
    assert _keyword(rviz[0], "executable").value == "rviz2"
    condition = _keyword(rviz[0], "condition")  # IfCondition(LaunchConfiguration("rviz")): only with rviz:=true
    assert condition.func.id == "IfCondition" and condition.args[0].func.id == "LaunchConfiguration"
    assert condition.args[0].args[0].value == "rviz"
    default = next(c for c in _calls(tree, "DeclareLaunchArgument")
                   if isinstance(c.args[0], ast.Constant) and c.args[0].value == "rviz")
    assert _keyword(default, "default_value").value == "false"  # RViz2 is optional: off unless asked for
    arguments = _keyword(rviz[0], "arguments")
    assert arguments.elts[0].value == "-d"
    path = arguments.elts[1]  # PathJoinSubstitution([FindPackageShare(PACKAGE), "rviz", "detector.rviz"])
    assert path.func.id == "PathJoinSubstitution"
    share, *parts = path.args[0].elts
    assert share.func.id == "FindPackageShare" and share.args[0].id == "PACKAGE"
    assert "/".join(p.value for p in parts) == "rviz/detector.rviz"
    assert (LAUNCH.parents[1] / "rviz" / "detector.rviz").is_file()
    assert "rviz2" in (ast.get_docstring(tree) or "")  # the docstring says rviz:=true needs rviz2 installed
    manifest = (LAUNCH.parents[1] / "package.xml").read_text()
    assert "<exec_depend>rviz2</exec_depend>" not in manifest  # optional, never a dependency


def test_the_console_scripts_the_launch_file_starts_exist():
    import re

    setup = (LAUNCH.parents[1] / "setup.py").read_text()
    scripts = set(re.findall(r'"(\S+) = perspectivenet_ros\.', setup))
    assert {"detector", "detector_lifecycle"} <= scripts
    assert 'glob("launch/*.launch.py")' in setup  # installed to share/perspectivenet_ros/launch
    assert '[f"{PACKAGE_NAME}/fastdds_large_frames.xml"]' in setup  # ... and the profile to .../config

"""Dependencies where they run: what the package imports is run time, what only tests import is test.

requirements.txt / requirements-jazzy.txt: run time; requirements-train.txt: training's weights
wheel; requirements-test-jazzy.txt (and requirements-test.txt, which includes it): tests. package.xml
says the same with exec_depend / test_depend, setup.py with its extras. Every rosdep key resolves on
Ubuntu Noble against a rosdistro checkout, when one is at ``$PN_ROSDISTRO`` or
``$PN_CACHE/rosdistro`` (``git clone --depth 1 https://github.com/ros/rosdistro``); skipped otherwise.
"""
from __future__ import annotations

import ast
import os
import re
import sys
import xml.etree.ElementTree as ET
from importlib.metadata import packages_distributions
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("perspectivenet_core", "perspectivenet_ros")
#: Ubuntu release of ROS 2 Jazzy.
UBUNTU = "noble"


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements(name: str) -> set[str]:
    """Distribution names of a requirements file, following ``-r`` includes."""
    names: set[str] = set()
    for line in (REPO / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("-r "):
            names |= requirements(line[3:].strip())
        elif line:
            names.add(_norm(re.split(r"[<>=!~;\[ ]", line, maxsplit=1)[0]))
    return names


def imported_distributions(folders: list[Path]) -> dict[str, set[str]]:
    """``{distribution: {file, …}}`` of the third-party imports (top level or in functions) under ``folders``.

    ROS packages (the ``ros-*`` wheels) are left out: package.xml's exec_depend lists them.
    """
    dists = packages_distributions()
    found: dict[str, set[str]] = {}
    for folder in folders:
        for path in folder.rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    modules = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    modules = [node.module]
                else:
                    continue
                for module in modules:
                    top = module.split(".")[0]
                    if top in sys.stdlib_module_names or top in PACKAGES:
                        continue
                    owners = [_norm(d) for d in dists.get(top, [])]
                    if any(d.startswith("ros-") for d in owners):
                        continue  # a ROS package (its wheels, as `ros-jazzy-*` and `ros-*`, both claim it)
                    for dist in owners:
                        found.setdefault(dist, set()).add(str(path.relative_to(REPO)))
    return found


def test_the_package_imports_only_run_time_and_training_requirements():
    run_time = requirements("requirements.txt")
    allowed = run_time | requirements("requirements-train.txt")
    used = imported_distributions([REPO / p for p in PACKAGES])
    assert "torch" in used and "rosbags" in used  # the scan sees the imports
    stray = {d: sorted(files) for d, files in used.items() if d not in allowed}
    assert not stray, f"imported by the package but not a run-time requirement: {stray}"
    assert not run_time & requirements("requirements-test-jazzy.txt"), "a test library among the run-time pins"
    jazzy = requirements("requirements-jazzy.txt")
    assert jazzy <= run_time, f"requirements-jazzy.txt pins what requirements.txt lacks: {jazzy - run_time}"


def test_tests_and_benchmarks_import_only_listed_requirements():
    listed = (requirements("requirements.txt") | requirements("requirements-train.txt")
              | requirements("requirements-test.txt"))
    used = imported_distributions([REPO / "test", REPO / "bench", REPO / "tools"])
    assert {"pycocotools", "shapely", "mcap"} <= set(used)
    stray = {d: sorted(files) for d, files in used.items() if d not in listed}
    assert not stray, f"imported by tests, benchmarks or tools but in no requirements file: {stray}"


def _setup_extras() -> dict[str, list[str]]:
    tree = ast.parse((REPO / "setup.py").read_text())
    (value,) = [n.value for n in tree.body if isinstance(n, ast.AnnAssign) and getattr(n.target, "id", "") == "EXTRAS"]
    return ast.literal_eval(value)


def test_setup_extras_name_the_training_and_test_requirements():
    extras = {k: {_norm(n) for n in v} for k, v in _setup_extras().items()}
    assert extras["train"] == requirements("requirements-train.txt")
    assert extras["test"] == requirements("requirements-test-jazzy.txt") | {"pytest"}


def _manifest() -> dict[str, list[str]]:
    root = ET.parse(REPO / "package.xml").getroot()
    return {kind: [e.text.strip() for e in root.iter(kind)] for kind in ("exec_depend", "test_depend")}


def test_package_xml_keeps_test_libraries_out_of_exec_depend():
    deps = _manifest()
    for key in ("mcap-ros2-support", "python3-shapely", "python3-hypothesis", "python3-pytest"):
        assert key in deps["test_depend"] and key not in deps["exec_depend"], key


def _rosdistro() -> Path | None:
    for root in (os.environ.get("PN_ROSDISTRO"), os.environ.get("PN_CACHE") and f"{os.environ['PN_CACHE']}/rosdistro"):
        if root and (Path(root) / "rosdep" / "python.yaml").is_file():
            return Path(root)
    return None


def _resolves_on_ubuntu(rule) -> bool:
    ubuntu = rule.get("ubuntu") if isinstance(rule, dict) else None
    if isinstance(ubuntu, dict) and "pip" not in ubuntu:
        ubuntu = ubuntu.get(UBUNTU, ubuntu.get("*"))
    return bool(ubuntu)


def test_every_rosdep_key_resolves_on_jazzy():
    root = _rosdistro()
    if root is None:
        pytest.skip("no rosdistro checkout at $PN_ROSDISTRO or $PN_CACHE/rosdistro")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    rules: dict = {}
    for name in ("base.yaml", "python.yaml"):
        rules.update(yaml.load((root / "rosdep" / name).read_text(), Loader=loader))
    repos = yaml.load((root / "jazzy" / "distribution.yaml").read_text(), Loader=loader)["repositories"]
    ros = {p for name, r in repos.items() if "release" in r for p in (r["release"].get("packages") or [name])}
    keys = [k for kind in _manifest().values() for k in kind]
    unresolved = [k for k in keys if k not in ros and not _resolves_on_ubuntu(rules.get(k))]
    assert not unresolved, f"rosdep keys that do not resolve on Jazzy / Ubuntu {UBUNTU}: {unresolved}"

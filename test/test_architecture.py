"""The package's layering, read from the source with ``ast``: imports only point down.

From the bottom: the categories, geometry and device rules; the network and the drawing code;
checkpoint I/O; data; the Predictor; the evaluation; the engine (training, recipe). A module may
import its own unit and the units below it, never one above (so the Predictor does not pull in
the trainer, and the data code does not depend on the evaluation).
"""
import ast
from pathlib import Path

import pytest
import torch

CORE = Path(__file__).resolve().parents[1] / "perspectivenet_core"
LAYERS = (
    {"__init__", "categories", "geometry", "device"},
    {"model", "visualization"},
    {"checkpoint"},
    {"data"},
    {"predictor"},
    {"evaluation"},
    {"engine"},
)
LEVEL = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}


def _unit(path: Path) -> str:
    return path.relative_to(CORE).with_suffix("").parts[0]


def _imported_units(path: Path) -> set[str]:
    """perspectivenet_core units that ``path`` imports (absolute or relative, at any depth)."""
    package = ["perspectivenet_core", *path.relative_to(CORE).parent.parts]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                target = package[:len(package) - node.level + 1] + (node.module.split(".") if node.module else [])
            else:
                target = (node.module or "").split(".")
            names = [target + [a.name] for a in node.names] if len(target) == 1 else [target]
        elif isinstance(node, ast.Import):
            names = [a.name.split(".") for a in node.names]
        else:
            continue
        found |= {t[1] for t in names if t[0] == "perspectivenet_core" and len(t) > 1}
    return found


def test_every_unit_has_a_layer():
    units = {_unit(p) for p in CORE.rglob("*.py")}
    assert units <= set(LEVEL), f"new units need a place in LAYERS: {sorted(units - set(LEVEL))}"


def test_imports_only_point_down():
    upward = []
    for path in sorted(CORE.rglob("*.py")):
        unit = _unit(path)
        for other in _imported_units(path) - {unit}:
            if other in LEVEL and LEVEL[other] >= LEVEL[unit]:
                upward.append(f"{path.relative_to(CORE.parent)} imports perspectivenet_core.{other}")
    assert upward == []


def test_the_graph_reader_sees_an_upward_import(tmp_path, monkeypatch):
    """The check above can fail: a predictor module importing the engine is caught."""
    fake = tmp_path / "perspectivenet_core"
    (fake / "predictor").mkdir(parents=True)
    bad = fake / "predictor" / "x.py"
    bad.write_text("from ..engine.trainer import Trainer\nfrom perspectivenet_core import engine\n")
    monkeypatch.setattr(__import__(__name__), "CORE", fake)
    assert _imported_units(bad) == {"engine"}


def test_one_device_rule_for_predictor_trainer_and_node():
    from perspectivenet_core.device import resolve_device
    from perspectivenet_ros.model import resolve_device as node_device
    from perspectivenet_ros.params import ParameterError

    assert resolve_device("cpu") == torch.device("cpu") == resolve_device(torch.device("cpu"))
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="'gpu'"):
        resolve_device("gpu")
    with pytest.raises(ParameterError, match="parameter 'device' = 'gpu'"):
        node_device("gpu")
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="CUDA is not available"):
            resolve_device("cuda:1")
        with pytest.raises(ParameterError, match="parameter 'device' = 'cuda'"):
            node_device("cuda")
    else:
        assert resolve_device("cuda", local_rank=0) == torch.device("cuda:0")


def test_no_package_module_reaches_into_the_checkout():
    """Installed (pip, colcon) the packages live in site-packages: a path computed from ``__file__``
    up to the repository (config/, docs/, data/) would point there. Checkout tools live in tools/.
    """
    offenders = []
    for package in (CORE, CORE.parent / "perspectivenet_ros"):
        for path in sorted(package.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Attribute) and node.attr == "parents" and "__file__" in ast.unparse(node):
                    offenders.append(f"{path.relative_to(CORE.parent)}: {ast.unparse(node)}")
    assert offenders == []

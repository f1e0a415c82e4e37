"""Run the doctests of every geometry module, so ``pytest test/`` (``make test``) checks them."""
import doctest
import importlib
import pkgutil

import pytest

import perspectivenet_core.geometry as geometry

#: Reference values (by hand, Monte-Carlo): `make test-kernels` reruns them under other kernels.
pytestmark = pytest.mark.numerics

MODULES = sorted(
    f"{geometry.__name__}.{info.name}" for info in pkgutil.iter_modules(geometry.__path__)
)

#: Modules whose conventions are pinned by hand-checkable examples (STYLE.md).
WITH_EXAMPLES = {"frames", "boxes", "camera", "flip"}


def test_geometry_modules_found():
    assert {"frames", "boxes", "camera", "flip", "omni3d"} <= {m.rsplit(".", 1)[1] for m in MODULES}


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"
    if name.rsplit(".", 1)[1] in WITH_EXAMPLES:
        assert result.attempted > 0, f"{name} lost its doctest examples"

"""Run the doctests of the evaluation modules (hand-checkable IoU, AP and error examples)."""
import doctest
import importlib

import pytest

#: Reference values by hand and by Monte-Carlo: `make test-kernels` reruns them under other kernels.
pytestmark = pytest.mark.numerics

WITH_EXAMPLES = ["iou", "iou_oriented", "ap", "errors", "predictions", "head_health"]


@pytest.mark.parametrize("name", WITH_EXAMPLES)
def test_doctests(name):
    module = importlib.import_module(f"perspectivenet_core.evaluation.{name}")
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} doctest(s) failed in {name}"
    assert result.attempted > 0, f"{name} lost its doctest examples"

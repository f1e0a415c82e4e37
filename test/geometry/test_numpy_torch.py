"""Every public geometry function gives the same answer for float64 numpy arrays and tensors."""
import inspect

import numpy as np
import pytest
import torch

from geometry_cases import cases
from perspectivenet_core import geometry as G

PUBLIC = sorted(n for n in G.__all__ if inspect.isfunction(getattr(G, n)))


def _flat(out):
    return list(out) if isinstance(out, tuple) else [out]


def test_every_public_function_has_a_case():
    assert set(cases()) == set(PUBLIC)


@pytest.mark.parametrize("degenerate", [False, True], ids=["generic", "degenerate"])
@pytest.mark.parametrize("name", PUBLIC)
def test_numpy_and_torch_agree(name, degenerate):
    fn, args = getattr(G, name), cases(degenerate)[name]
    out_np = _flat(fn(*args))
    out_t = _flat(fn(*[torch.from_numpy(a.copy()) for a in args]))  # tensors cannot have negative strides
    assert len(out_np) == len(out_t)
    for a, t in zip(out_np, out_t):
        assert isinstance(a, np.ndarray) and a.dtype == np.float64, \
            f"{name} returned {type(a)} {getattr(a, 'dtype', '')}"
        assert isinstance(t, torch.Tensor) and t.dtype == torch.float64
        np.testing.assert_allclose(a, t.numpy(), rtol=1e-12, atol=1e-12)
        assert np.isfinite(a).all()

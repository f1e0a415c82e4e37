"""Fixtures of the model tests (helpers in model_scenes.py)."""
from __future__ import annotations

import pytest
import torch


@pytest.fixture
def images() -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    return [torch.rand(3, 128, 128, generator=g) for _ in range(2)]


@pytest.fixture(autouse=True)
def _seed_and_one_thread():
    """Seeded, single-threaded: on the shared 2-core machine two threads contend (10× slower under load)."""
    torch.manual_seed(0)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)

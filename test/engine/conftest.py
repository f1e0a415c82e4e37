"""Fixtures of the engine tests: real SynthRooms scenes, one torch thread."""
import pytest
import torch

from engine_helpers import synth_set


@pytest.fixture(scope="session")
def synth_json(tmp_path_factory):
    """Three 171 x 128 SynthRooms scenes (seeds 0-2) as Omni3D JSON."""
    return synth_set(tmp_path_factory.mktemp("synth3"), seeds=(0, 1, 2))


@pytest.fixture(autouse=True)
def one_torch_thread():
    """The shared 2-core machine is busy: one intra-op thread is several times faster than two here."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)

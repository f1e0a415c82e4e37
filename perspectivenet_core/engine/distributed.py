"""Data-parallel plumbing: process group from ``torchrun``'s environment, and the data order.

Data order (the same for any number of processes, and a pure function of the seed and
the iteration, so a resumed run needs no sampler state): the index stream is the
concatenation of one permutation of ``range(n)`` per epoch, epoch ``e``'s drawn with
seed ``(seed, e)``; iteration ``i`` takes the global batch ``stream[i·B : (i+1)·B]``
and process ``r`` of ``W`` takes the contiguous slice ``[r·B/W, (r+1)·B/W)`` of it.

Convention:
    Loss averaging. Each process computes the mean of its per-sample losses and
    DistributedDataParallel averages gradients over processes, so a step equals one
    process on the whole global batch whenever the per-sample losses do not depend on
    the batch composition (see ``Trainer``: forward chunks of ``images_per_forward``
    images, each chunk's random RoI sampling seeded from the chunk's first sample).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import torch
import torch.distributed as dist
from torch.utils.data import Sampler


@dataclass(frozen=True)
class DistInfo:
    """Where this process stands in the process group (rank 0 of 1 when not distributed)."""

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def enabled(self) -> bool:
        return self.world_size > 1


def init_distributed(device: torch.device) -> DistInfo:
    """Join the process group described by torchrun's ``RANK``/``WORLD_SIZE``/``LOCAL_RANK``
    (gloo on CPU, nccl on CUDA); a single process without them.
    """
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return DistInfo()
    info = DistInfo(rank=int(os.environ["RANK"]), world_size=world, local_rank=int(os.environ.get("LOCAL_RANK", 0)))
    if not dist.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        if device.type == "cuda":
            torch.cuda.set_device(device)
        dist.init_process_group(backend=backend)
    return info


def shutdown_distributed() -> None:
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


def barrier(info: DistInfo) -> None:
    if info.enabled:
        dist.barrier()


def all_reduce_mean(values: torch.Tensor, info: DistInfo) -> torch.Tensor:
    """Mean of ``values`` over processes (a copy; the input unchanged)."""
    out = values.detach().clone()
    if info.enabled:
        dist.all_reduce(out, op=dist.ReduceOp.SUM)
        out /= info.world_size
    return out


def all_gather_ints(values: list[int], info: DistInfo, device: torch.device) -> list[int]:
    """Concatenation over ranks (in rank order) of equally long integer lists."""
    t = torch.tensor(values, dtype=torch.int64, device=device)
    if not info.enabled:
        return t.tolist()
    parts = [torch.empty_like(t) for _ in range(info.world_size)]
    dist.all_gather(parts, t)
    return torch.cat(parts).tolist()


def epoch_permutation(n: int, seed: int, epoch: int) -> np.ndarray:
    """The order of ``range(n)`` in ``epoch`` (a pure function of seed and epoch)."""
    return np.random.default_rng([seed, epoch]).permutation(n)


def local_slice(batch_size: int, info: DistInfo) -> slice:
    """This process's contiguous share of a global batch."""
    if batch_size % info.world_size:
        raise ValueError(f"global batch_size {batch_size} is not divisible by the {info.world_size} processes")
    per = batch_size // info.world_size
    return slice(info.rank * per, (info.rank + 1) * per)


class IterationBatchSampler(Sampler[list[int]]):
    """Yields, from ``start_iter`` to ``max_iters``, this process's sample positions per iteration.

    Items are *global sample numbers* ``iteration·B + j`` (j over this process's slice),
    which ``SampleSource`` turns into ``(index, epoch, sample number)``: the DataLoader then
    knows both what to load and how to seed its augmentation.
    """

    def __init__(self, batch_size: int, start_iter: int, max_iters: int, info: DistInfo) -> None:
        self.batch_size, self.start_iter, self.max_iters = batch_size, start_iter, max_iters
        self.slice = local_slice(batch_size, info)

    def __iter__(self) -> Iterator[list[int]]:
        for it in range(self.start_iter, self.max_iters):
            base = it * self.batch_size
            yield list(range(base + self.slice.start, base + self.slice.stop))

    def __len__(self) -> int:
        return max(0, self.max_iters - self.start_iter)

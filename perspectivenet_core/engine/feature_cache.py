"""A feature cache: the frozen trunk's outputs of every training image and its mirror image, on disk.

With ``ModelConfig.frozen_trunk`` the trunk's stride-8/16/32 maps of an image never change, so a run
with ``TrainConfig.feature_cache`` computes them once and trains the rest of the network from them
(:class:`CachedSceneDataset` → :class:`~perspectivenet_core.model.trunk_features.TrunkFeatures`).

A cache is one folder::

    cache.json      the key, the map shapes, how many images are done (the build resumes from there)
    level0.npy ...  float16 (N, 2, C, H, W) per trunk level, memory-mapped; [:, 0] the image, [:, 1] its mirror

It is keyed by :class:`CacheKey` — the trunk, the weights file's SHA-256, the image set (ids and
pixels, in order) and the input geometry (image, resized and padded size, normalisation). ``"auto"``
puts it under ``$PN_CACHE/features/<trunk>-<key digest>``, so a change of any of them builds a new
one; a folder that holds a cache of another key is refused with the fields that differ.

Augmentation: the stored mirror images serve the flip (drawn by the dataset as for images) and box
jitter moves only targets; photometric augmentation cannot act on stored maps (TrainConfig refuses it).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn
from torch.utils.data import Dataset

from ..data.dataset import SceneDataset
from ..model.backbone import lite_weights_file
from ..model.config import IMAGENET, ModelConfig
from ..model.trunk_features import TrunkFeatures

log = logging.getLogger(__name__)

FORMAT_VERSION = 1
META_FILE = "cache.json"
#: ``TrainConfig.feature_cache`` value for a folder under ``$PN_CACHE/features/`` named by the key.
AUTO = "auto"
#: Images per trunk forward while building (both orientations of each).
BUILD_BATCH = 4
_HASH_CHUNK = 1 << 20


def default_cache_root() -> Path:
    """``$PN_CACHE``, else ``~/.cache/perspectivenet``: where data, runs and feature caches live."""
    env = os.environ.get("PN_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "perspectivenet"


@dataclass(frozen=True)
class CacheKey:
    """What the stored maps depend on; a cache is used only by a run with the same key."""

    trunk: str  # ModelConfig.backbone
    weights_sha256: str  # SHA-256 of the trunk's weights file (the wheel's file for "imagenet")
    image_set: str  # SHA-256 over the images' ids and pixels (file bytes), in dataset order
    num_images: int  # images in the set
    input_size: tuple[tuple[int, int], tuple[int, int], tuple[int, int]]  # (H, W): image, resized, padded
    normalisation: tuple[tuple[float, ...], tuple[float, ...]]  # the transform's (mean, std)

    def digest(self) -> str:
        """A short name of the key (folder names of ``"auto"`` caches)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))  # tuples as lists: comparable with a file's

    def differences(self, stored: dict[str, Any]) -> list[str]:
        """``field: cache has X, this run has Y`` for every field of ``stored`` (a cache's key) that differs."""
        own = self.to_dict()
        return [f"{k}: the cache has {stored.get(k)!r}, this run has {own[k]!r}"
                for k in own if stored.get(k) != own[k]]


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_HASH_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def weights_file(cfg: ModelConfig) -> Path:
    """The file ``cfg.backbone_weights`` reads the trunk from."""
    if cfg.backbone_weights is None:
        raise ValueError("a feature cache needs ModelConfig.backbone_weights (the frozen trunk's weights)")
    return lite_weights_file(cfg.backbone) if cfg.backbone_weights == IMAGENET else Path(cfg.backbone_weights)


def image_set_sha256(dataset: SceneDataset) -> str:
    """SHA-256 over each record's id and pixels (its file's bytes, or its in-memory array), in order."""
    digest = hashlib.sha256()
    for rec in dataset.records:
        digest.update(f"{rec.image_id};".encode())
        if rec.image is not None:
            digest.update(np.ascontiguousarray(rec.image).tobytes())
        else:
            root = Path(dataset.root) if dataset.root is not None else Path()
            digest.update(file_sha256(root / str(rec.file_name)).encode())
    return digest.hexdigest()


def cache_key(cfg: ModelConfig, dataset: SceneDataset, model: nn.Module) -> CacheKey:
    """The key of ``dataset``'s cache for ``model`` (its transform gives the resized and padded size).

    Raises:
        ValueError: the dataset's images have more than one size (a batch of cached maps needs one).
    """
    if not callable(getattr(model.backbone, "trunk_features", None)):
        raise ValueError(f"a feature cache needs a trunk + FPN backbone (EfficientNet-Lite); got {cfg.backbone!r}")
    sizes = sorted({dataset.output_size(i) for i in range(len(dataset))})
    if len(sizes) != 1:
        raise ValueError(f"a feature cache needs images of one size (after short_side); the training set has "
                         f"{len(sizes)} (width, height) sizes, e.g. {sizes[:4]}")
    width, height = sizes[0]
    transform = model.transform
    was_training = transform.training
    transform.eval()
    with torch.no_grad():
        image_list, _ = transform([torch.zeros(3, height, width)])
    transform.train(was_training)
    resized = tuple(int(v) for v in image_list.image_sizes[0])
    padded = tuple(int(v) for v in image_list.tensors.shape[-2:])
    return CacheKey(trunk=cfg.backbone, weights_sha256=file_sha256(weights_file(cfg)),
                    image_set=image_set_sha256(dataset), num_images=len(dataset),
                    input_size=((height, width), resized, padded),  # type: ignore[arg-type]
                    normalisation=(tuple(cfg.image_mean), tuple(cfg.image_std)))


class FeatureCache:
    """A complete cache folder, memory-mapped read-only: ``features(index, mirrored)``."""

    def __init__(self, folder: Path, key: CacheKey) -> None:
        meta = _read_meta(folder)
        if meta is None:
            raise FileNotFoundError(f"feature cache {folder}: no {META_FILE} (not built)")
        _check_key(folder, meta, key)
        if meta["done"] != meta["count"]:
            raise ValueError(f"feature cache {folder}: built for {meta['done']} of {meta['count']} images "
                             "(interrupted); open it with ensure_feature_cache to finish the build")
        self.folder, self.key, self.meta = folder, key, meta
        self.levels = [np.load(folder / f"level{i}.npy", mmap_mode="r") for i in range(len(meta["levels"]))]

    def __len__(self) -> int:
        return int(self.meta["count"])

    def features(self, index: int, mirrored: bool) -> TrunkFeatures:
        """The stored maps of image ``index`` (or of its mirror image): float16, a batch of one."""
        image, resized, padded = (tuple(s) for s in self.key.input_size)
        levels = [torch.from_numpy(np.array(level[index, int(mirrored)]))[None] for level in self.levels]
        return TrunkFeatures(levels, image, resized, padded)  # type: ignore[arg-type]

    def size_bytes(self) -> int:
        return sum((self.folder / f"level{i}.npy").stat().st_size for i in range(len(self.levels)))


class CachedSceneDataset(Dataset):
    """``SceneDataset`` items with the stored trunk maps in place of the pixels: ``(TrunkFeatures, target)``.

    The flip and box jitter are drawn by ``dataset`` exactly as for images (same seed, epoch, index),
    so a cached run sees the same samples as one from images; a flipped sample gets the mirror's maps.
    """

    def __init__(self, dataset: SceneDataset, cache: FeatureCache) -> None:
        if len(cache) != len(dataset):
            raise ValueError(f"feature cache {cache.folder} holds {len(cache)} images; the dataset has {len(dataset)}")
        self.dataset, self.cache = dataset, cache

    def set_epoch(self, epoch: int) -> None:
        self.dataset.set_epoch(epoch)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> tuple[TrunkFeatures, dict[str, Tensor]]:
        target, flipped = self.dataset.target(index)
        return self.cache.features(index, flipped), target


def cache_folder(spec: str, key: CacheKey) -> Path:
    """The folder ``TrainConfig.feature_cache`` names: ``"auto"`` → ``$PN_CACHE/features/<trunk>-<digest>``."""
    return default_cache_root() / "features" / f"{key.trunk}-{key.digest()}" if spec == AUTO else Path(spec)


def ensure_feature_cache(spec: str, dataset: SceneDataset, model: nn.Module, cfg: ModelConfig, *,
                         build: bool = True) -> FeatureCache:
    """Open the cache ``spec`` names for ``dataset`` and ``model``, building (or finishing) it first if needed.

    ``build=False`` (the other processes of a distributed run, after rank 0 built it) only opens.

    Raises:
        ValueError: the folder holds a cache of another key (the message names each differing field).
    """
    key = cache_key(cfg, dataset, model)
    folder = cache_folder(spec, key)
    meta = _read_meta(folder)
    if meta is not None:
        _check_key(folder, meta, key)
    if build and (meta is None or meta["done"] < meta["count"]):
        build_feature_cache(folder, key, dataset, model)
    return FeatureCache(folder, key)


def build_feature_cache(folder: Path, key: CacheKey, dataset: SceneDataset, model: nn.Module) -> dict[str, Any]:
    """Compute and store the trunk's maps of every image of ``dataset`` and of its mirror; resumes a partial build.

    Returns:
        the cache's metadata (``build_s``: seconds spent building, over all attempts).
    """
    folder.mkdir(parents=True, exist_ok=True)
    meta = _read_meta(folder)
    was_training = model.training
    model.eval()
    try:
        if meta is None:
            first = _trunk_maps(model, [dataset.image(0, flip=False)])
            meta = {"format": FORMAT_VERSION, "key": key.to_dict(), "count": len(dataset), "done": 0, "build_s": 0.0,
                    "build_cpu_s": 0.0,
                    "levels": [list(f.shape[1:]) for f in first]}
            for i, shape in enumerate(meta["levels"]):
                np.lib.format.open_memmap(folder / f"level{i}.npy", mode="w+", dtype=np.float16,
                                          shape=(len(dataset), 2, *shape))
            _write_meta(folder, meta)
        levels = [np.load(folder / f"level{i}.npy", mmap_mode="r+") for i in range(len(meta["levels"]))]
        log.info("feature cache %s: building %d of %d images (trunk %s)", folder, meta["count"] - meta["done"],
                 meta["count"], key.trunk)
        for start in range(meta["done"], meta["count"], BUILD_BATCH):
            t0, c0 = time.perf_counter(), time.process_time()
            stop = min(start + BUILD_BATCH, meta["count"])
            images = [dataset.image(i, flip=flip) for i in range(start, stop) for flip in (False, True)]
            maps = _trunk_maps(model, images)
            for level, f in zip(levels, maps):
                level[start:stop] = f.to(torch.float16).reshape(stop - start, 2, *f.shape[1:]).numpy()
                level.flush()
            meta["done"], meta["build_s"] = stop, meta["build_s"] + time.perf_counter() - t0
            meta["build_cpu_s"] = meta.get("build_cpu_s", 0.0) + time.process_time() - c0  # for curves per CPU-minute
            _write_meta(folder, meta)
    finally:
        model.train(was_training)
    return meta


def _trunk_maps(model: nn.Module, images: list[Tensor]) -> list[Tensor]:
    """The trunk's maps (on the CPU) of uint8 images, through the model's own transform (resize, normalise, pad).

    The images go to the model's device (a GPU build) and the maps come back for the memory-mapped files.
    """
    device = next(model.parameters()).device
    with torch.no_grad():
        image_list, _ = model.transform([img.to(device).float().div_(255.0) for img in images])
        return [f.cpu() for f in model.backbone.trunk_features(image_list.tensors)]


def _check_key(folder: Path, meta: dict[str, Any], key: CacheKey) -> None:
    if meta.get("format") != FORMAT_VERSION:
        raise ValueError(f"feature cache {folder}: format {meta.get('format')!r}, this version reads "
                         f"{FORMAT_VERSION}; delete the folder to rebuild it")
    diff = key.differences(meta["key"])
    if diff:
        raise ValueError(f"feature cache {folder} was built for another configuration: " + "; ".join(diff)
                         + ". Use feature_cache='auto' (one folder per key) or another folder, or delete this one")


def _read_meta(folder: Path) -> dict[str, Any] | None:
    path = folder / META_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _write_meta(folder: Path, meta: dict[str, Any]) -> None:
    tmp = folder / f"{META_FILE}.tmp"
    tmp.write_text(json.dumps(meta, indent=1) + "\n")
    os.replace(tmp, folder / META_FILE)

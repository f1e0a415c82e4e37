"""The torch Dataset of annotated images, with 3D-consistent flips and resizing.

``SceneDataset[i]`` is ``(image, target)``: ``image`` a ``Tensor[3, H, W]`` float32 in
[0, 1] (RGB) and ``target`` a dict (TEAM.md's contract):

=============  ==================  ===========================================
key            shape / dtype       meaning
=============  ==================  ===========================================
boxes          (N, 4) float32      2D boxes (x1, y1, x2, y2), pixels of *this* image
labels         (N,) int64          class id + 1 (0 is background), 1..C
boxes3d        (N, 7) float32      boxes in L (cx, cy, cz, dx, dy, dz, yaw)
points         (N, 9, 2) float32   perspective points, pixels of this image
K              (3, 3) float32      intrinsics of this image
pitch, roll    () float32          radians
ignore         (N,) bool           present but skipped by losses / evaluation
visibility     (N,) float32        in [0, 1]
image_id       () int64
=============  ==================  ===========================================

Convention: the augmentations keep the annotations *exactly* consistent — after a
flip (:func:`~perspectivenet_core.geometry.flip_annotation`: ``u → W − 1 − u``, roll
→ −roll, yaw → −yaw, corners re-ordered) or a resize (``u → s·(u + ½) − ½`` with
:func:`~perspectivenet_core.geometry.scale_intrinsics`), ``points`` still equal
``perspective_points(boxes3d, K, pitch, roll)``. ``box_jitter`` only moves the 2D boxes.
Random draws depend only on ``(seed, epoch, index)`` (see :meth:`SceneDataset.set_epoch`).
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import Tensor

from ..categories import CLASS_TO_ID, CLASSES, typical_extents
from ..geometry import (clip_boxes2d, flip_annotation, flip_boxes2d, flip_perspective_points, normalize_points,
                        scale_intrinsics, scale_points)
from .omni3d_json import read_dataset
from .records import ImageRecord

__all__ = ["SceneDataset", "collate", "class_mean_sizes", "template_centres"]

#: Jittered boxes keep at least this width/height (pixels); otherwise the box is left unjittered.
MIN_JITTERED_SIZE = 1.0


class SceneDataset(torch.utils.data.Dataset):
    """Image records (or an Omni3D-style JSON) as model inputs and targets.

    Args:
        records_or_json: a sequence of :class:`ImageRecord` or the path of a JSON
            read with :func:`.omni3d_json.read_dataset`.
        short_side: resize so that min(H, W) equals this (None: keep the size);
            ``cv2.INTER_AREA`` when shrinking, ``INTER_LINEAR`` when enlarging.
        flip_prob: probability of a horizontal, 3D-consistent flip.
        seed: base seed of the random draws (≥ 0).
        root: folder of the image files (default: the JSON's folder).
        box_jitter: shift each 2D box side by up to this fraction of the box's
            width / height (uniform), clipped to the image.
        photometric: probability of the image-only domain randomisation
            (:func:`photometric_transform`: colour, blur, sensor noise, JPEG); the
            annotations are untouched by it.
    """

    def __init__(
        self,
        records_or_json: Sequence[ImageRecord] | str | Path,
        *,
        short_side: int | None = None,
        flip_prob: float = 0.0,
        seed: int = 0,
        root: str | Path | None = None,
        box_jitter: float = 0.0,
        photometric: float = 0.0,
    ):
        if isinstance(records_or_json, (str, Path)):
            path = Path(records_or_json)
            root = path.parent if root is None else root
            records = read_dataset(path, root=root)
        else:
            records = list(records_or_json)
        if short_side is not None and short_side <= 0:
            raise ValueError(f"short_side must be a positive number of pixels or None; got {short_side}")
        if not 0.0 <= flip_prob <= 1.0:
            raise ValueError(f"flip_prob must be in [0, 1]; got {flip_prob}")
        if not 0.0 <= box_jitter < 0.5:
            raise ValueError(f"box_jitter must be in [0, 0.5); got {box_jitter}")
        if not 0.0 <= photometric <= 1.0:
            raise ValueError(f"photometric must be a probability in [0, 1]; got {photometric}")
        if seed < 0:
            raise ValueError(f"seed must be ≥ 0; got {seed}")
        for rec in records:
            for j, o in enumerate(rec.objects):
                if o.category not in CLASS_TO_ID:
                    raise ValueError(f"image {rec.image_id}, object {j}: unknown category {o.category!r}")
        self.records = records
        self.root = root
        self.short_side, self.flip_prob, self.seed, self.box_jitter = short_side, flip_prob, seed, box_jitter
        self.photometric = photometric
        self._photometric = photometric_transform() if photometric > 0 else None
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Select the random draws of this epoch (call before each epoch, like DistributedSampler)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, index: int) -> tuple[Tensor, dict[str, Tensor]]:
        rng = self._rng(index)
        target, flip = self._target(index, rng)
        chw = self.image(index, flip=flip)
        if self._photometric is not None and rng.random() < self.photometric:
            with torch.random.fork_rng(devices=[]):  # the draws follow (seed, epoch, index), as the rest
                torch.manual_seed(int(rng.integers(2**62)))
                chw = self._photometric(chw)
        return chw.float().div_(255.0), target

    def target(self, index: int) -> tuple[dict[str, Tensor], bool]:
        """Item ``index``'s target and whether it is mirrored, as ``self[index]`` draws them, without its pixels.

        A feature cache pairs it with the stored trunk output of the image (or of its mirror image).
        """
        return self._target(index, self._rng(index))

    def image(self, index: int, *, flip: bool) -> Tensor:
        """Item ``index``'s pixels, mirrored if ``flip`` and resized to ``short_side``: uint8 ``Tensor[3, H, W]``.

        No photometric transform: that is drawn per sample in ``self[index]``.
        """
        rec = self.records[index]
        image = rec.load_image(self.root)
        if image.shape != (rec.height, rec.width, 3) or image.dtype != np.uint8:
            raise ValueError(f"image {rec.image_id}: pixels are {image.dtype} {image.shape}, "
                             f"the record says ({rec.height}, {rec.width}, 3) uint8")
        if flip:
            image = image[:, ::-1]
        new_w, new_h = self.output_size(index)
        if (new_w, new_h) != (rec.width, rec.height):
            interp = cv2.INTER_AREA if new_w < rec.width else cv2.INTER_LINEAR
            image = cv2.resize(np.ascontiguousarray(image), (new_w, new_h), interpolation=interp)
        return torch.from_numpy(np.ascontiguousarray(image.transpose(2, 0, 1)))

    def output_size(self, index: int) -> tuple[int, int]:
        """``(width, height)`` of item ``index``'s image as this dataset returns it (after ``short_side``)."""
        rec = self.records[index]
        if self.short_side is None:
            return rec.width, rec.height
        s = self.short_side / min(rec.height, rec.width)
        return max(1, round(rec.width * s)), max(1, round(rec.height * s))

    def _rng(self, index: int) -> np.random.Generator:
        return np.random.default_rng((self.seed, self.epoch, index))

    def _target(self, index: int, rng: np.random.Generator) -> tuple[dict[str, Tensor], bool]:
        """The target of item ``index`` (draws the flip and the box jitter from ``rng``, in that order)."""
        rec = self.records[index]
        n = len(rec.objects)
        K = np.asarray(rec.K, dtype=np.float64)
        pitch, roll = float(rec.pitch), float(rec.roll)
        boxes = np.array([o.box2d for o in rec.objects], dtype=np.float64).reshape(n, 4)
        boxes3d = np.array([o.box3d for o in rec.objects], dtype=np.float64).reshape(n, 7)
        points = np.array([o.points for o in rec.objects], dtype=np.float64).reshape(n, 9, 2)
        flip, jitter = rng.random() < self.flip_prob, rng.uniform(-1.0, 1.0, (n, 4))

        if flip:
            K, roll_t, boxes3d, boxes, points = flip_annotation(rec.width, K, roll, boxes3d, boxes, points)
            roll = float(np.asarray(roll_t).reshape(-1)[0])
        width, height = self.output_size(index)
        if (width, height) != (rec.width, rec.height):
            sx, sy = width / rec.width, height / rec.height
            K, boxes, points = scale_intrinsics(K, sx, sy), scale_points(boxes, sx, sy), scale_points(points, sx, sy)
        if self.box_jitter > 0 and n:
            boxes = _jitter(boxes, jitter * self.box_jitter, width, height)

        target = {
            "boxes": torch.as_tensor(boxes, dtype=torch.float32),
            "labels": torch.tensor([CLASS_TO_ID[o.category] + 1 for o in rec.objects], dtype=torch.int64),
            "boxes3d": torch.as_tensor(boxes3d, dtype=torch.float32),
            "points": torch.as_tensor(points, dtype=torch.float32),
            "K": torch.as_tensor(K, dtype=torch.float32),
            "pitch": torch.tensor(pitch, dtype=torch.float32),
            "roll": torch.tensor(roll, dtype=torch.float32),
            "ignore": torch.tensor([bool(o.ignore) for o in rec.objects], dtype=torch.bool),
            "visibility": torch.tensor([float(o.visibility) for o in rec.objects], dtype=torch.float32),
            "image_id": torch.tensor(int(rec.image_id), dtype=torch.int64),
        }
        return target, bool(flip)


def _jitter(boxes: np.ndarray, fractions: np.ndarray, width: int, height: int) -> np.ndarray:
    """Shift box sides by ``fractions`` (N, 4) of the box size, clip to the image, keep valid boxes."""
    wh = np.concatenate([boxes[:, 2:] - boxes[:, :2]] * 2, 1)
    out = boxes + fractions * wh
    out = clip_boxes2d(out, float(width), float(height))
    bad = (out[:, 2] - out[:, 0] < MIN_JITTERED_SIZE) | (out[:, 3] - out[:, 1] < MIN_JITTERED_SIZE)
    out[bad] = boxes[bad]
    return out


def collate(batch: list[tuple[Tensor, dict[str, Tensor]]]) -> tuple[list[Tensor], list[dict[str, Tensor]]]:
    """Batch for detection models: images of different sizes stay a list, as torchvision expects."""
    images, targets = zip(*batch) if batch else ((), ())
    return list(images), list(targets)


def class_mean_sizes(records: Sequence[ImageRecord]) -> np.ndarray:
    """Mean full extents ``(dx, dy, dz)`` per class over non-ignored objects.

    Returns:
        np.ndarray[C, 3] float64 in :data:`CLASSES` order; classes without samples
        take :func:`~perspectivenet_core.categories.typical_extents`.
    """
    sums = np.zeros((len(CLASSES), 3))
    counts = np.zeros(len(CLASSES))
    for rec in records:
        for o in rec.objects:
            if not o.ignore:
                c = CLASS_TO_ID[o.category]
                sums[c] += np.asarray(o.box3d, dtype=np.float64)[3:6]
                counts[c] += 1
    means = typical_extents().copy()
    seen = counts > 0
    means[seen] = sums[seen] / counts[seen, None]
    return means


#: k-means of :func:`template_centres`: iterations, tolerance and restarts (cv2.kmeans).
KMEANS_ITERS, KMEANS_EPS, KMEANS_ATTEMPTS = 50, 1e-4, 3


def template_centres(records: Sequence[ImageRecord], num_templates: int,
                     value_range: tuple[float, float] = (0.0, 1.0), seed: int = 0) -> np.ndarray:
    """Per-class k-means centres of the GT perspective-point sets in their extended boxes.

    Each non-ignored object's 9 points, normalised in the extended box of its 2D box
    (``geometry.normalize_points``) and clipped to ``value_range``, is one 18-vector; the
    ``num_templates`` centres of each class (``cv2.kmeans``) initialise that class's templates.
    The flip augmentation is included (each set is used as it is and mirrored), so the centres
    cover both mirror images of a view.

    Returns:
        np.ndarray[C, K, 9, 2] in :data:`CLASSES` order; a class with fewer than K objects
        repeats what it has, one with none gets the mean of all objects.
    """
    per_class: list[list[np.ndarray]] = [[] for _ in CLASSES]
    for rec in records:
        for o in rec.objects:
            pts = np.asarray(o.points, dtype=np.float64).reshape(9, 2)
            if o.ignore or not np.isfinite(pts).all():
                continue
            box = np.asarray(o.box2d, dtype=np.float64).reshape(1, 4)
            if (box[0, 2:] <= box[0, :2]).any():
                continue
            norm = np.clip(normalize_points(pts[None], box)[0], *value_range)
            flipped = flip_perspective_points(pts[None], float(rec.width))  # as the flip augmentation
            mirrored = np.clip(normalize_points(flipped, flip_boxes2d(box, float(rec.width)))[0], *value_range)
            per_class[CLASS_TO_ID[o.category]] += [norm, mirrored]
    everything = [p for sets in per_class for p in sets]
    fallback = np.mean(everything, 0) if everything else np.full((9, 2), 0.5)
    out = np.empty((len(CLASSES), num_templates, 9, 2))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, KMEANS_ITERS, KMEANS_EPS)
    cv2.setRNGSeed(seed)
    for c, sets in enumerate(per_class):
        if len(sets) < num_templates:
            base = sets or [fallback]
            out[c] = [base[k % len(base)] for k in range(num_templates)]
            continue
        data = np.stack(sets).reshape(len(sets), 18).astype(np.float32)
        _, _, centres = cv2.kmeans(data, num_templates, None, criteria, KMEANS_ATTEMPTS, cv2.KMEANS_PP_CENTERS)
        out[c] = centres.reshape(num_templates, 9, 2)
    return out


def photometric_transform() -> torch.nn.Module:
    """Domain randomisation of a uint8 ``Tensor[3, H, W]`` image: each part with probability ½.

    torchvision v2 transforms: colour (brightness, contrast, saturation ±40 %, hue ±0.05),
    Gaussian blur (σ 0.1–1.5 px), sensor noise (σ 0.03); and OpenCV's JPEG at quality 30–95. SynthRooms'
    renderer is clean; real cameras blur, add noise and compress.
    """
    from torchvision.transforms import v2

    half = lambda t: v2.RandomApply([t], p=0.5)  # noqa: E731
    return v2.Compose([
        half(v2.ColorJitter(brightness=0.4, contrast=0.4, saturation=0.4, hue=0.05)),
        half(v2.GaussianBlur(kernel_size=5, sigma=(0.1, 1.5))),
        half(v2.Compose([v2.ToDtype(torch.float32, scale=True), v2.GaussianNoise(sigma=0.03),
                         v2.ToDtype(torch.uint8, scale=True)])),
        half(JpegRoundTrip(quality=(30, 95))),
    ])


class JpegRoundTrip(torch.nn.Module):
    """JPEG compression artefacts: encode and decode a uint8 ``Tensor[3, H, W]`` with OpenCV.

    The quality is drawn uniformly from ``quality`` with torch's generator (as the torchvision
    transforms around it, whose JPEG codec is deprecated).
    """

    def __init__(self, quality: tuple[int, int]) -> None:
        super().__init__()
        self.quality = quality

    def forward(self, image: Tensor) -> Tensor:
        q = int(torch.randint(self.quality[0], self.quality[1] + 1, ()).item())
        ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(image.permute(1, 2, 0).numpy()[:, :, ::-1]),
                               [cv2.IMWRITE_JPEG_QUALITY, q])
        if not ok:
            raise RuntimeError(f"OpenCV could not JPEG-encode an image of shape {tuple(image.shape)}")
        decoded = cv2.imdecode(buf, cv2.IMREAD_COLOR)[:, :, ::-1]
        return torch.from_numpy(np.ascontiguousarray(decoded.transpose(2, 0, 1)))

"""Hostile compressed frames for the tests (importable from any test: test/ is on the path through its conftest)."""
from __future__ import annotations

import zlib

import cv2
import numpy as np

#: A smooth 128×96 picture (any content works; a small real JPEG/PNG is built from it).
RGB = cv2.resize(np.random.default_rng(2).integers(0, 256, (6, 8, 3), dtype=np.uint8), (128, 96))


def jpeg_claiming(width: int, height: int, rgb: np.ndarray = RGB) -> bytes:
    """A small real JPEG whose frame header (SOF0) is rewritten to claim ``width`` × ``height``."""
    data = bytearray(cv2.imencode(".jpg", rgb)[1].tobytes())
    sof = data.index(b"\xff\xc0")
    data[sof + 5:sof + 9] = height.to_bytes(2, "big") + width.to_bytes(2, "big")
    return bytes(data)


def png_claiming(width: int, height: int) -> bytes:
    """A small real PNG whose IHDR claims ``width`` × ``height`` (CRC fixed, so libpng reads on)."""
    data = bytearray(cv2.imencode(".png", RGB)[1].tobytes())
    data[16:24] = width.to_bytes(4, "big") + height.to_bytes(4, "big")
    data[29:33] = zlib.crc32(bytes(data[12:29])).to_bytes(4, "big")
    return bytes(data)

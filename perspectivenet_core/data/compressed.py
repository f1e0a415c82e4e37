"""Compressed frames (JPEG, PNG): the size a header declares, and decoding with the codec's warnings caught.

:func:`declared_size` reads width and height from a JPEG frame header (SOF) or a PNG IHDR
chunk without decoding anything, so a 600-byte file that claims 30000×30000 pixels is refused
before OpenCV allocates 2.7 GB for it. :func:`decode` runs ``cv2.imdecode`` with the
process's stderr (fd 2) redirected: libjpeg and libpng print their warnings ("Corrupt JPEG
data: premature end of data segment") there, straight from C, once per frame and outside any
logging; they come back as a list instead. Anything else written to fd 2 meanwhile (another
thread's log line) is passed on to the real stderr unchanged.

:mod:`.bag_messages` turns the ``ValueError`` raised here into its ``BadInputError`` kinds.
"""
from __future__ import annotations

import os
import sys
import tempfile
import threading

import cv2
import numpy as np

JPEG_MAGIC = b"\xff\xd8"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: JPEG start-of-frame markers (baseline, extended, progressive, lossless; Huffman or arithmetic).
#: Not SOF: 0xC4 (DHT), 0xC8 (JPG), 0xCC (DAC).
_JPEG_SOF = frozenset((0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF))
_JPEG_EOI, _JPEG_SOS = 0xD9, 0xDA
#: Lines libjpeg (jerror.h) and libpng write to stderr while decoding, by their start.
CODEC_MESSAGES = ("Corrupt JPEG data", "Premature end of JPEG file", "Unknown Adobe color transform",
                  "Inconsistent progression sequence", "Warning: unknown JFIF", "Invalid SOS parameters",
                  "Application transferred too many", "libpng warning", "libpng error")
#: Warnings after which the picture is still whole (junk between segments, metadata): the frame is used.
HARMLESS_WARNINGS = ("extraneous bytes before marker", "unknown JFIF revision", "Unknown Adobe color transform",
                     "bad ICC marker", "libpng warning")


def _u16(data: np.ndarray, i: int) -> int:
    return (int(data[i]) << 8) | int(data[i + 1])


def _jpeg_size(data: np.ndarray) -> tuple[int, int]:
    i, n = 2, data.size
    while i + 4 <= n:
        if data[i] != 0xFF:  # junk between segments: libjpeg skips it too (with a warning)
            i += 1
            continue
        marker = int(data[i + 1])
        if marker == 0xFF:  # fill byte
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # TEM, RSTn: no length
            i += 2
            continue
        if marker in (_JPEG_EOI, _JPEG_SOS):
            break
        length = _u16(data, i + 2)
        if length < 2:
            raise ValueError(f"JPEG: segment 0x{marker:02x} at byte {i} has length {length}")
        if marker in _JPEG_SOF:
            if i + 9 > n:
                break
            return _u16(data, i + 7), _u16(data, i + 5)
        i += 2 + length
    raise ValueError("JPEG: no frame header (SOF) before the image data")


def _png_size(data: np.ndarray) -> tuple[int, int]:
    if data.size < 24 or bytes(data[12:16]) != b"IHDR":
        raise ValueError("PNG: no IHDR chunk")
    return int.from_bytes(bytes(data[16:20]), "big"), int.from_bytes(bytes(data[20:24]), "big")


def declared_size(data: np.ndarray) -> tuple[str, int, int]:
    """``(format, width, height)`` a compressed frame declares in its header, without decoding it.

    Args:
        data: (n,) uint8, the message's bytes.

    Returns:
        ``("jpeg" | "png", width, height)`` as the header states them (possibly 0).

    Raises:
        ValueError: neither a JPEG nor a PNG stream, or no size in its header.
    """
    head = bytes(data[:8])
    if head.startswith(JPEG_MAGIC):
        return ("jpeg", *_jpeg_size(data))
    if head == PNG_MAGIC:
        return ("png", *_png_size(data))
    raise ValueError(f"neither JPEG nor PNG (first bytes {head.hex(' ')}); only those two are decoded")


class _StderrTrap:
    """Redirects fd 2 into a private file while the codec runs (one decode at a time)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._fd: int | None = None  # an unlinked temporary file, kept for the process's life

    def run(self, fn, *args):
        """``(fn(*args), the codec's stderr lines)``; other lines written meanwhile go on to stderr."""
        with self._lock:
            if self._fd is None:
                self._fd, path = tempfile.mkstemp(prefix="perspectivenet-stderr-")
                os.unlink(path)
            sink = self._fd
            os.ftruncate(sink, 0)
            os.lseek(sink, 0, os.SEEK_SET)
            sys.stderr.flush()
            saved = os.dup(2)
            os.dup2(sink, 2)
            try:
                result = fn(*args)
            finally:
                os.dup2(saved, 2)
                os.close(saved)
            os.lseek(sink, 0, os.SEEK_SET)
            text = os.read(sink, os.fstat(sink).st_size).decode("utf-8", "replace") if os.fstat(sink).st_size else ""
        ours, others = [], []
        for line in text.splitlines():
            (ours if line.startswith(CODEC_MESSAGES) else others).append(line)
        if others:
            os.write(2, ("\n".join(others) + "\n").encode())
        return result, ours


_TRAP = _StderrTrap()


def decode(data: np.ndarray) -> tuple[np.ndarray | None, list[str], str]:
    """Decode a JPEG or PNG as OpenCV does (IMREAD_COLOR), with libjpeg's / libpng's stderr lines caught.

    Returns:
        ``(BGR uint8 (H, W, 3) or None, the codec's warning lines, OpenCV's error text or "")``.
    """
    def run():
        try:
            return cv2.imdecode(data, cv2.IMREAD_COLOR), ""
        except cv2.error as error:
            return None, " ".join(str(error).split())

    (bgr, error), warnings = _TRAP.run(run)
    return bgr, warnings, error


def damaging(warnings: list[str]) -> list[str]:
    """The warnings after which part of the picture is missing or wrong (not in :data:`HARMLESS_WARNINGS`)."""
    return [w for w in warnings if not any(h in w for h in HARMLESS_WARNINGS)]

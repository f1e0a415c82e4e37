"""One writer per run folder (and per recipe cache): an OS lock that dies with its process.

``with hold_lock(folder):`` takes an exclusive ``flock`` on ``folder/.lock`` (created if
missing) and writes the holder's pid into it. The kernel drops the lock when the process
ends, however it ends, so a killed run never leaves a stale lock behind; a second writer
gets :class:`FolderBusyError` at once, naming the folder and the holding process.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

#: The lock file inside a locked folder.
LOCK_FILE = ".lock"


class FolderBusyError(RuntimeError):
    """Another process holds the folder's lock."""


@contextlib.contextmanager
def hold_lock(folder: str | Path, what: str = "run folder") -> Iterator[Path]:
    """Hold the exclusive lock of ``folder`` for the ``with`` block.

    Raises:
        FolderBusyError: another live process holds it (the message names the folder and its pid).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise FolderBusyError(f"{what} {folder} is in use by process {holder} (one writer at a time; "
                                  "wait for it or stop it)") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield path
    finally:
        os.close(fd)  # closing the descriptor releases the lock

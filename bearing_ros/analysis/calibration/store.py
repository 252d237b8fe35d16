"""Where calibration curves are kept: in memory (bounded) or on disk, shared between processes.

A store maps a curve's key (:func:`~.key.calibration_key`) to the curve (:class:`~.curve.Curve`,
the one module of the package a store depends on). :class:`MemoryStore` keeps the most recently
used curves of this process; :class:`DiskStore` keeps them as ``<dir>/calibration/<key>.npz``
behind a memory store, with a per-key ``flock`` so that processes started together simulate a
curve once. Nothing here picks a directory on its own:
:func:`bearing_ros.cache.default_cache_dir` is what the command line and the nodes offer as
the default of their ``--calibration-cache`` option and ``calibration_cache`` parameter.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Iterator, Protocol

from ...cache import MEMORY_ONLY, default_cache_dir
from .curve import Curve

MEMORY_CURVES = 64
"""Curves a :class:`MemoryStore` keeps by default (about 40 kB each)."""


class CurveStore(Protocol):
    """What a :class:`~.calibrator.Calibrator` needs of a store."""

    def get(self, key: str) -> Curve | None:
        """The curve stored under ``key``, or None."""

    def put(self, key: str, curve: Curve) -> None:
        """Keep ``curve`` under ``key``."""

    def lock(self, key: str) -> contextlib.AbstractContextManager[None]:
        """Held while the curve of ``key`` is being made."""


class MemoryStore:
    """The ``capacity`` most recently used curves of this process; thread-safe."""

    def __init__(self, capacity: int = MEMORY_CURVES) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, got {capacity}")
        self.capacity = capacity
        self._curves: OrderedDict[str, Curve] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._curves)

    def get(self, key: str) -> Curve | None:
        with self._lock:
            curve = self._curves.get(key)
            if curve is not None:
                self._curves.move_to_end(key)
            return curve

    def put(self, key: str, curve: Curve) -> None:
        with self._lock:
            self._curves[key] = curve
            self._curves.move_to_end(key)
            while len(self._curves) > self.capacity:
                self._curves.popitem(last=False)

    def lock(self, key: str) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext()


class DiskStore:
    """Curves as ``<directory>/calibration/<key>.npz``, read through a :class:`MemoryStore`.

    A damaged file counts as absent (the curve is made again); a read-only or full disk only
    costs speed (the curve stays in memory). Writes are atomic (temporary file, rename).
    """

    def __init__(self, directory: str | Path, memory: MemoryStore | None = None) -> None:
        self.directory = Path(directory)
        self.memory = MemoryStore() if memory is None else memory

    def path(self, key: str) -> Path:
        return self.directory / "calibration" / f"{key}.npz"

    def get(self, key: str) -> Curve | None:
        curve = self.memory.get(key)
        if curve is None and self.path(key).is_file():
            try:
                curve = Curve.load(self.path(key))
            except (OSError, ValueError, KeyError):  # damaged: made again
                return None
            self.memory.put(key, curve)
        return curve

    def put(self, key: str, curve: Curve) -> None:
        self.memory.put(key, curve)
        try:
            curve.save(self.path(key))
        except OSError:  # read-only or full: the curve stays in memory
            pass

    @contextlib.contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """An exclusive ``flock`` on ``<key>.lock`` (nothing where the directory is not
        writable: the only cost of not locking is a curve simulated twice)."""
        try:
            self.path(key).parent.mkdir(parents=True, exist_ok=True)
            handle = os.fdopen(os.open(self.path(key).with_suffix(".lock"),  # never via a link
                                       os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW, 0o666), "a")
        except OSError:
            yield
            return
        with handle:
            fcntl.flock(handle, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)



def open_store(where: str | Path | None = "") -> CurveStore:
    """The store a ``--calibration-cache`` option or ``calibration_cache`` parameter names.

    ``""`` (the default) is :func:`default_cache_dir`; :data:`MEMORY_ONLY` or None a
    :class:`MemoryStore`; anything else a :class:`DiskStore` at that directory (``~`` expanded).
    """
    if where == "":
        where = default_cache_dir()
    if where is None or where == MEMORY_ONLY:
        return MemoryStore()
    return DiskStore(Path(where).expanduser())

"""Where calibration banks are kept: in memory (bounded) or on disk, shared between processes.

A store maps a bank's key (:func:`~.key.calibration_key`) to the bank (:class:`~.bank.Bank`,
the one module of the package a store depends on). :class:`MemoryStore` keeps the most recently
used banks of this process; :class:`DiskStore` keeps them as ``<dir>/calibration/<key>.npz``
behind a memory store, with a per-key ``flock`` so that processes started together simulate a
bank once. Nothing here picks a directory on its own:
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
from .bank import Bank

MEMORY_CURVES = 64
"""Banks a :class:`MemoryStore` keeps by default (about 25 kB each)."""


class BankStore(Protocol):
    """What a :class:`~.calibrator.Calibrator` needs of a store."""

    def get(self, key: str) -> Bank | None:
        """The bank stored under ``key``, or None."""

    def put(self, key: str, bank: Bank) -> None:
        """Keep ``bank`` under ``key``."""

    def lock(self, key: str) -> contextlib.AbstractContextManager[None]:
        """Held while the bank of ``key`` is being made."""


class MemoryStore:
    """The ``capacity`` most recently used banks of this process; thread-safe."""

    def __init__(self, capacity: int = MEMORY_CURVES) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be at least 1, got {capacity}")
        self.capacity = capacity
        self._banks: OrderedDict[str, Bank] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._banks)

    def get(self, key: str) -> Bank | None:
        with self._lock:
            bank = self._banks.get(key)
            if bank is not None:
                self._banks.move_to_end(key)
            return bank

    def put(self, key: str, bank: Bank) -> None:
        with self._lock:
            self._banks[key] = bank
            self._banks.move_to_end(key)
            while len(self._banks) > self.capacity:
                self._banks.popitem(last=False)

    def lock(self, key: str) -> contextlib.AbstractContextManager[None]:
        return contextlib.nullcontext()


class DiskStore:
    """Curves as ``<directory>/calibration/<key>.npz``, read through a :class:`MemoryStore`.

    A damaged file counts as absent (the bank is made again); a read-only or full disk only
    costs speed (the bank stays in memory). Writes are atomic (temporary file, rename).
    """

    def __init__(self, directory: str | Path, memory: MemoryStore | None = None) -> None:
        self.directory = Path(directory)
        self.memory = MemoryStore() if memory is None else memory

    def path(self, key: str) -> Path:
        return self.directory / "calibration" / f"{key}.npz"

    def get(self, key: str) -> Bank | None:
        bank = self.memory.get(key)
        if bank is None and self.path(key).is_file():
            try:
                bank = Bank.load(self.path(key))
            except (OSError, ValueError, KeyError):  # damaged: made again
                return None
            self.memory.put(key, bank)
        return bank

    def put(self, key: str, bank: Bank) -> None:
        self.memory.put(key, bank)
        try:
            bank.save(self.path(key))
        except OSError:  # read-only or full: the bank stays in memory
            pass

    @contextlib.contextmanager
    def lock(self, key: str) -> Iterator[None]:
        """An exclusive ``flock`` on ``<key>.lock`` (nothing where the directory is not
        writable: the only cost of not locking is a bank simulated twice)."""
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



def open_store(where: str | Path | None = "") -> BankStore:
    """The store a ``--calibration-cache`` option or ``calibration_cache`` parameter names.

    ``""`` (the default) is :func:`default_cache_dir`; :data:`MEMORY_ONLY` or None a
    :class:`MemoryStore`; anything else a :class:`DiskStore` at that directory (``~`` expanded).
    """
    if where == "":
        where = default_cache_dir()
    if where is None or where == MEMORY_ONLY:
        return MemoryStore()
    return DiskStore(Path(where).expanduser())

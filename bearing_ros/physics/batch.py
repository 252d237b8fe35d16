"""Many cases of the model at once, on all cores: :func:`simulate_batch`.

Cases that share ball count, cage speed and step and have no cage slip run in lock-step blocks of
:data:`~bearing_ros.physics.kernels.LOCKSTEP_LANES` (:func:`~bearing_ros.physics.kernels.lockstep`,
vectorised over the cases); the others one by one. Every case is a
:class:`~bearing_ros.physics.integrator.StreamingSimulator` whose public kernel state the blocks
advance, so case k equals the single stream with seed :func:`case_seed` to rounding. The blocks
run on one thread pool for the process (:func:`executor`), one thread per core this process may
use.
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..defaults import FS_HZ
from .integrator import StreamingSimulator, sample_count
from .kernels import LOCKSTEP_LANES, lockstep
from .model import Model

BATCH_BLOCK_S = 0.25
"""Simulated seconds integrated per batch call (bounds the fine-grid buffers)."""


def case_seed(seed: int | None, case: int) -> int | None:
    """Seed of case ``case`` in :func:`simulate_batch`: ``seed + case`` (None stays None)."""
    return None if seed is None else seed + case


def simulate_batch(models: Sequence[Model], duration_s: float, fs_hz: float = FS_HZ, *,
                   settle_s: float = 0.0, noise_rms: float = 0.0, seed: int | None = None,
                   cage_slip: float = 0.0,
                   progress: Callable[[float], None] | None = None) -> np.ndarray:
    """Many cases at once, (n_cases, 2, n), spread over all cores.

    Case k equals ``simulate(models[k], duration_s, fs_hz, settle_s=settle_s,
    noise_rms=noise_rms, seed=case_seed(seed, k), cage_slip=cage_slip)`` to rounding (tested to
    1e-7 of the peak; the differences seen are 1e-13 to 1e-9). Models may differ in anything,
    bearing and speed included: they are grouped internally by ball count and speed, each group
    integrated in lock-step blocks vectorised over its cases (see the module docstring); with
    ``cage_slip`` every case has its own ball angles and runs alone. All on all cores.
    ``progress``, when given, is called after every block of :data:`BATCH_BLOCK_S` with the
    fraction of the simulated time (settling included) done, 0-1.

    Raises:
        ValueError: for an empty ``models`` or bad arguments.
    """
    models = list(models)
    if not models:
        raise ValueError("models must hold at least one model")
    sims = [StreamingSimulator(m, fs_hz, noise_rms=noise_rms, seed=case_seed(seed, k),
                               cage_slip=cage_slip) for k, m in enumerate(models)]
    fs = sims[0].fs_hz
    n = sample_count("duration_s", duration_s, fs)
    out = np.empty((len(sims), 2, n))
    block = max(1, int(round(BATCH_BLOCK_S * fs)))
    settle = sample_count("settle_s", settle_s, fs)
    for start in range(0, settle, block):
        _next_batch(sims, min(block, settle - start))
        if progress is not None:
            progress(min(start + block, settle) / (settle + n))
    for start in range(0, n, block):
        stop = min(start + block, n)
        out[:, :, start:stop] = _next_batch(sims, stop - start)
        if progress is not None:
            progress((settle + stop) / (settle + n))
    return out


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity, which a container or ``taskset`` can
    narrow below the machine's count)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1  # platforms without affinity masks


_pool: tuple[int, ThreadPoolExecutor] | None = None  # (pid of the creator, pool)
_pool_lock = threading.Lock()


def executor() -> ThreadPoolExecutor:
    """The process's thread pool for kernel calls, created on first use with
    :func:`usable_cores` threads and reused by every batch (a forked child makes its own)."""
    global _pool
    with _pool_lock:
        if _pool is None or _pool[0] != os.getpid():
            _pool = (os.getpid(), ThreadPoolExecutor(usable_cores(),
                                                     thread_name_prefix="bearing_ros-batch"))
        return _pool[1]


def _run_parallel(tasks: list[Callable[[], None]]) -> None:
    """Run kernel calls (the kernels release the GIL) on all usable cores; one runs inline."""
    if len(tasks) <= 1 or usable_cores() <= 1:
        for task in tasks:
            task()
        return
    pool = executor()
    for future in [pool.submit(task) for task in tasks]:
        future.result()


def _next_batch(sims: list[StreamingSimulator], n: int) -> np.ndarray:
    """``next(n)`` of every simulator with the integration done on all cores, (n_sims, 2, n).

    Simulators sharing ball count, cage speed and step, without cage slip or a geometric spall,
    run in lock-step blocks (:func:`~bearing_ros.physics.kernels.lockstep`); the others one by
    one (their own ``next``). Each task also filters its own output, so the decimation runs in
    parallel too.
    """
    out = np.empty((len(sims), 2, n))
    alone = [k for k, s in enumerate(sims)  # own ball angles each, or a geometric spall
             if s.cage_slip > 0 or not s.kernel.lockstep_capable]
    groups: dict[tuple, list[int]] = {}
    for k, s in enumerate(sims):
        if s.cage_slip == 0 and s.kernel.lockstep_capable:
            groups.setdefault((s.fine_needed(n), s.kernel.lockstep_group), []).append(k)

    def single(k: int) -> None:
        out[k] = sims[k].next(n)

    def block(members: list[int]) -> None:
        group = [sims[k] for k in members]
        fine = lockstep([s.kernel for s in group], group[0].fine_needed(n))
        for j, (k, s) in enumerate(zip(members, group)):
            out[k] = s.finish(fine[j], n)

    tasks = [functools.partial(single, k) for k in alone]
    tasks += [functools.partial(block, members[lo:lo + LOCKSTEP_LANES])
              for members in groups.values() for lo in range(0, len(members), LOCKSTEP_LANES)]
    _run_parallel(tasks)
    return out

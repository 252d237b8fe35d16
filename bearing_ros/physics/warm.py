"""Compiled kernels loaded the same way in every process: :func:`cache_kernels`.

Numba's freshly compiled machine code and the code it writes to its on-disk cache can round
differently in the last bits (seen here with ``fastmath`` kernels: a record made by a process that
compiled the kernels differs by ~1e-11 relative from the same record made by a process that
loaded them; numba/numba#10617 reports fresh and cached code optimised differently). A process
that calls :func:`cache_kernels` before its first kernel call loads them from the cache, so every
such process makes the same records to the bit.
"""

from __future__ import annotations

import functools
import subprocess
import sys


def exercise() -> None:
    """Run every kernel once on a tiny case (a lock-step block and a lone run with cage slip),
    compiling or loading each one."""
    from .batch import simulate_batch
    from .integrator import simulate
    from .model import make_model

    model = make_model()
    simulate_batch([model], 0.002)
    simulate(model, 0.002, cage_slip=0.01, seed=0)


@functools.cache
def cache_kernels() -> None:
    """Compile the kernels into numba's on-disk cache in a child process (or find them there),
    so that this process's first kernel call loads them from the cache. Call it before that
    first call; later calls do nothing.

    Raises:
        RuntimeError: when the child process fails (its stderr in the message).
    """
    child = kernel_process()
    _, err = child.communicate()
    if child.returncode != 0:
        raise RuntimeError(f"compiling the kernels failed: {err.strip()[-2000:]}")


def kernel_process() -> subprocess.Popen:
    """A child process that runs :func:`exercise` (its stderr piped, as text): the kernels
    compiled into numba's on-disk cache, or found there."""
    return subprocess.Popen([sys.executable, "-c",
                             "from bearing_ros.physics.warm import exercise; exercise()"],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)

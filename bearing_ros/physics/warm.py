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
    """Run every kernel once on a tiny case (a lock-step block, a lone run with cage slip, and a
    speed ramp that comes to rest at the model's speed, whose second chunk resets the kernel's
    speeds), compiling or loading each one."""
    from .batch import simulate_batch
    from .integrator import StreamingSimulator, simulate
    from .model import make_model
    from .speed import SpeedProfile

    model = make_model()
    simulate_batch([model], 0.002)
    simulate(model, 0.002, cage_slip=0.01, seed=0)
    rpm = model.operating.rpm
    ramp = StreamingSimulator(model, rpm_profile=SpeedProfile((0.0, 0.001), (0.9 * rpm, rpm)))
    ramp.next(64)
    ramp.next(64)


@functools.cache
def cache_kernels() -> None:
    """Compile the kernels into numba's on-disk cache in a child process (or find them there),
    so that this process's first kernel call loads them from the cache. Call it before that
    first call; later calls do nothing.

    Raises:
        RuntimeError: when the child process fails (its stderr in the message).
    """
    done = subprocess.run([sys.executable, "-c",
                           "from bearing_ros.physics.warm import exercise; exercise()"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling the kernels failed: {done.stderr.strip()[-2000:]}")

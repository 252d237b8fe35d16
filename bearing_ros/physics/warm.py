"""Compiled kernels loaded the same way in every process: :func:`cache_kernels`.

Numba's freshly compiled machine code and the code it writes to its on-disk cache can round
differently in the last bits (seen here with ``fastmath`` kernels: a record made by a process that
compiled the kernels differs by ~1e-11 relative from the same record made by a process that
loaded them; numba/numba#10617 reports fresh and cached code optimised differently). A process
that calls :func:`cache_kernels` before its first kernel call loads them from the cache, so every
such process makes the same records to the bit.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..io.files import open_regular, write_replacing

if TYPE_CHECKING:
    from .rig import Realism


PACKAGE = Path(__file__).resolve().parents[1]
"""The ``bearing_ros`` folder this module belongs to: its sources and numba's cache files are
what a stamp notes, and its path names the stamp."""

PARTS = ("lockstep", "lone", "rig")
"""The kernels :func:`exercise` runs, in groups that compile independently: a lock-step block
(:func:`~bearing_ros.physics.batch.simulate_batch`, about 50 s of CPU cold); a lone run with
cage slip and a speed ramp that comes to rest at the model's speed, whose second chunk resets the
kernel's speeds (:mod:`~bearing_ros.physics.integrator`, about 33 s); and a lone run of a rig with
every source of :class:`~bearing_ros.physics.rig.Realism` on (the kernel's rig variant and the
output chain, :mod:`~bearing_ros.physics.chain`, about 38 s)."""
PAPER_RIG = PARTS[:2]
"""The parts a simulation without :class:`~bearing_ros.physics.rig.Realism` runs: what the demo,
the calibration and the datasets compile (the default of :func:`cache_kernels`)."""


def exercise(part: str | None = None) -> None:
    """Run the kernels of one of :data:`PARTS` (None: all) once on a tiny case, compiling or
    loading each one."""
    from .model import make_model
    from .speed import SpeedProfile

    if part not in (None, *PARTS):
        raise ValueError(f"part must be one of {PARTS} or None, got {part!r}")
    model = make_model()
    if part in (None, "lockstep"):
        from .batch import simulate_batch

        simulate_batch([model], 0.002)
    if part in (None, "lone"):
        from .integrator import StreamingSimulator, simulate

        simulate(model, 0.002, cage_slip=0.01, seed=0)
        rpm = model.operating.rpm
        ramp = StreamingSimulator(model, rpm_profile=SpeedProfile((0.0, 0.001), (0.9 * rpm, rpm)))
        ramp.next(64)
        ramp.next(64)
    if part in (None, "rig"):
        from .integrator import simulate

        simulate(model, 0.002, realism=every_source(), seed=0)


def every_source() -> Realism:
    """A :class:`~bearing_ros.physics.rig.Realism` with every source and the whole chain on
    (small levels: for compiling, not for a rig)."""
    from .rig import Daq, MachineForce, Mode, Realism, ShaftForces, Surface, Tone

    return Realism(surface=Surface(waviness_um=0.1, roughness_um=0.01),
                   shaft_forces=ShaftForces(unbalance_kg_m=1e-5, misalignment_n=1.0),
                   machine=MachineForce(force_n_per_rthz=0.1), modes=(Mode(3000.0, 0.05, 0.1),),
                   tones=(Tone(50.0, 0.01),), daq=Daq(noise_m_s2_per_rthz=1e-3), cage_slip=0.01)


@functools.cache
def cache_kernels(parts: tuple[str, ...] = PAPER_RIG) -> None:
    """Compile the kernels of ``parts`` (of :data:`PARTS`) into numba's on-disk cache in child
    processes, one per part at once (on two cores a cold cache takes about the longest part's
    time, not the sum), or find them there, so that this process's first kernel call loads them
    from the cache. Call it before that first call. Once the children have found or made them,
    a stamp in the package's cache directory (:func:`~bearing_ros.cache.default_cache_dir`)
    notes the cache's files; while none of them and no source file has changed, a later call
    (in any process: each Dask worker calls it when it joins) starts no child.

    Raises:
        RuntimeError: when a child process fails (its stderr in the message).
    """
    stamp = _stamp_path(parts)
    if stamp is not None and _read_stamp(stamp) == _cache_state():
        return
    children = kernel_processes(parts)
    errors = [child.communicate()[1] for child in children]
    for child, err in zip(children, errors):
        if child.returncode != 0:
            raise RuntimeError(f"compiling the kernels failed: {err.strip()[-2000:]}")
    state = _cache_state()
    if stamp is not None and state["cache"]:
        with contextlib.suppress(OSError):
            stamp.parent.mkdir(parents=True, exist_ok=True)
            write_replacing(stamp, json.dumps(state))


def _stamp_path(parts: tuple[str, ...]) -> Path | None:
    """Where :func:`cache_kernels` notes that the cache held ``parts`` (None: no disk cache):
    one stamp per package tree, so that two checkouts sharing a home keep theirs."""
    from ..cache import default_cache_dir

    base = default_cache_dir()
    if base is None:
        return None
    tree = hashlib.sha256(str(PACKAGE).encode()).hexdigest()[:12]
    return base / "kernels" / f"warm-{'-'.join(parts)}-{tree}.json"


def _read_stamp(path: Path) -> dict | None:
    try:
        with os.fdopen(open_regular(path), "rb") as handle:
            return json.loads(handle.read())
    except (OSError, ValueError):
        return None


def _cache_state() -> dict:
    """What a stamp of :func:`cache_kernels` vouches for: the interpreter, numba, where numba
    caches, and the size and mtime of every source file of the package and every file of numba's
    cache (``*.nbi``, ``*.nbc``) under the package and ``$NUMBA_CACHE_DIR``. Any change (a
    source edited, a cache file written or removed, another numba) and the children run again,
    so a process never compiles a kernel itself (see the module)."""
    from importlib.metadata import version

    numba_dir = os.environ.get("NUMBA_CACHE_DIR", "")
    cache_roots = [PACKAGE] + ([Path(numba_dir)] if numba_dir else [])

    def stat(paths) -> dict[str, list[int]]:
        out = {}
        for path in sorted(paths):
            with contextlib.suppress(OSError):
                st = path.stat()
                out[str(path)] = [st.st_mtime_ns, st.st_size]
        return out

    cache = [p for r in cache_roots for pattern in ("*.nbi", "*.nbc") for p in r.rglob(pattern)]
    return {"python": sys.version, "numba": version("numba"), "numba_cache_dir": numba_dir,
            "sources": stat(PACKAGE.rglob("*.py")), "cache": stat(cache)}


def kernel_processes(parts: tuple[str, ...] = PAPER_RIG) -> list[subprocess.Popen]:
    """Child processes that run :func:`exercise`, one per part of ``parts`` (their stderr
    piped, as text): the kernels compiled into numba's on-disk cache, or found there."""
    unknown = set(parts) - set(PARTS)
    if unknown:
        raise ValueError(f"parts must be of {PARTS}, got {sorted(unknown)}")
    return [subprocess.Popen([sys.executable, "-c", "from bearing_ros.physics.warm import "
                              f"exercise; exercise({part!r})"], stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            for part in parts]

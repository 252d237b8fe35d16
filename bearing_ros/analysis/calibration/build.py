"""Building a :class:`~.surface.Surface`: one task per (speed node, load node, condition), on a
Dask cluster (local, sized to the machine, or a running scheduler: the dataset engine's
:func:`~bearing_ros.dataset.engine.connect` and its kernel-warming worker plugin).

Each task simulates the draws x clearance nodes of its node (:func:`~.bank.simulate_node`) and
returns its :class:`~.bank.Bank` (a few kB), which the client writes at once into
``<SURFACE>.parts/<key>.npz``, the key a hash of everything the node depends on (the point and
its speed, load and condition, the build settings, the code's :func:`~.key.source_hash`): an
interrupted build keeps every node it finished, and the same command run again, or one over a
grid that shares nodes with it, makes only the rest. The surface is assembled when every node is
done and the parts removed.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import platform
import resource
import shutil
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ...dataset.engine import Progress
from ...physics.model import Operating
from ...physics.version import MODEL_VERSION
from .bank import Bank, simulate_node
from .key import source_hash
from .settings import BANKED_CONDITIONS, CalibrationSettings, OperatingPoint
from .surface import SURFACE_FORMAT, Surface, point_signature, settings_signature

CONDITIONS: tuple[str, ...] = BANKED_CONDITIONS
"""The conditions a surface holds by default (those the estimator gives a clearance for)."""
TASKS_PER_THREAD = 2


@dataclass(frozen=True)
class NodeTask:
    """One node to simulate (picklable, for a worker)."""

    point: OperatingPoint
    condition: str
    settings: CalibrationSettings
    draws: np.ndarray


def run_node(task: NodeTask) -> tuple[Bank, float]:
    """Simulate one node: its bank and the CPU seconds it took."""
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    windows = simulate_node(task.point, task.condition, task.settings, task.draws)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return Bank.from_windows(task.condition, task.settings.clearances_um, windows), cpu


def surface_meta(point: OperatingPoint, settings: CalibrationSettings, rpm: Sequence[float],
                 load_n: Sequence[float], conditions: Sequence[str]) -> dict[str, Any]:
    """The surface's ``meta`` (see :mod:`~.surface`), without the build's statistics."""
    import numba
    import scipy

    return {"format": SURFACE_FORMAT, "model_version": MODEL_VERSION,
            "code": source_hash(), "libraries": {"numpy": np.__version__,
                                                 "scipy": scipy.__version__,
                                                 "numba": numba.__version__},
            "point": point_signature(point), "settings": settings_signature(settings),
            "rpm": [float(r) for r in rpm], "load_n": [float(v) for v in load_n],
            "conditions": list(conditions)}


def node_key(meta: dict[str, Any], rpm: float, load_n: float, condition: str) -> str:
    """The key of one node's part: what it depends on (the surface's point, settings and code,
    its speed, load and condition), not the grid it is part of."""
    parts = {k: meta[k] for k in ("format", "model_version", "code", "libraries", "point",
                                  "settings")}
    text = json.dumps({**parts, "node": [float(rpm), float(load_n), condition]}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def build_surface(point: OperatingPoint, settings: CalibrationSettings, rpm: Sequence[float],
                  load_n: Sequence[float], out: str | Path, *,
                  conditions: Sequence[str] = CONDITIONS, scheduler: str | None = None,
                  workers: int | None = None, client: Any = None,
                  progress: Callable[[Progress], None] | None = None,
                  command: str = "") -> tuple[Surface, dict[str, float]]:
    """Build and write the surface of ``point`` (its rig, sample rate, noise...) over the
    ``rpm`` x ``load_n`` nodes; returns it and the build's statistics (nodes made, records,
    simulated seconds, wall and summed task CPU seconds).

    Raises:
        ValueError: for empty or unsorted nodes; DatasetError: for a cluster that cannot be
            reached.
    """
    from ...dataset.engine import connect

    rpm, load_n = sorted(float(r) for r in rpm), sorted(float(v) for v in load_n)
    if not rpm or not load_n or len(set(rpm)) != len(rpm) or len(set(load_n)) != len(load_n):
        raise ValueError("the speed and load nodes must be distinct and at least one each")
    out = Path(out)
    draws = settings.rig_draws(point.structure)
    meta = surface_meta(point, settings, rpm, load_n, conditions)
    parts_dir = out.with_name(out.name + ".parts")
    parts_dir.mkdir(parents=True, exist_ok=True)
    # speed nodes outward from the model's default speed: a partial build spans a speed range
    # around it (the parts can be assembled for a look before the end)
    first = Operating.rpm
    nodes = [(i, j, q) for i in sorted(range(len(rpm)), key=lambda i: (abs(rpm[i] - first), i))
             for j in range(len(load_n)) for q in range(len(conditions))]
    banks: dict[tuple[int, int, int], Bank] = {}
    paths = {(i, j, q): parts_dir / f"{node_key(meta, rpm[i], load_n[j], conditions[q])}.npz"
             for i, j, q in nodes}
    for node in nodes:
        path = paths[node]
        if path.is_file():
            with contextlib.suppress(OSError, ValueError, KeyError):
                banks[node] = Bank.load(path)
    per_node = draws.shape[0] * len(settings.clearances_um)
    stats = {"nodes": len(nodes), "nodes_made": 0, "records": 0, "simulated_s": 0.0,
             "wall_s": 0.0, "task_cpu_s": 0.0}
    pending = [n for n in nodes if n not in banks]
    if pending:
        from ...physics.warm import cache_kernels

        cache_kernels()
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(connect(scheduler, workers))
            _run(client, point, settings, draws, rpm, load_n, conditions, pending, paths,
                 banks, stats, per_node, len(nodes), progress)
    stats["simulated_s"] = stats["records"] * (settings.windows * point.window_s
                                               + settings.settle_s)
    meta["build"] = {"command": command, "host": platform.node(), "made_unix_s": time.time(),
                     **stats}
    surface = Surface.from_banks(rpm, load_n, conditions, banks, draws, meta)
    surface.save(out)
    shutil.rmtree(parts_dir, ignore_errors=True)
    return surface, stats


def _run(client: Any, point: OperatingPoint, settings: CalibrationSettings, draws: np.ndarray,
         rpm: list[float], load_n: list[float], conditions: Sequence[str],
         pending: list[tuple[int, int, int]], paths: dict[tuple[int, int, int], Path],
         banks: dict[tuple[int, int, int], Bank], stats: dict[str, float], per_node: int,
         total: int, progress: Callable[[Progress], None] | None) -> None:
    from dataclasses import replace

    from distributed import as_completed

    from ...dataset.engine import WarmKernels

    client.register_plugin(WarmKernels())
    threads = sum(client.nthreads().values())
    run_id = uuid.uuid4().hex[:8]
    queue = iter(pending)
    futures: dict[str, tuple[int, int, int]] = {}
    window = as_completed()

    def submit() -> None:
        node = next(queue, None)
        if node is not None:
            i, j, q = node
            task = NodeTask(replace(point, rpm=rpm[i], load_n=load_n[j]), conditions[q],
                            settings, draws)
            future = client.submit(run_node, task, key=f"bearing-ros-node-{i}-{j}-{q}-{run_id}",
                                   retries=1)
            futures[future.key] = node
            window.add(future)

    for _ in range(max(2, TASKS_PER_THREAD * threads)):
        submit()
    t0 = time.perf_counter()
    done = total - len(pending)
    for future in window:
        node = futures.pop(future.key)
        bank, cpu = future.result()  # a node failing every try stops the build; kept: the rest
        bank.save(paths[node])
        banks[node] = bank
        future.release()
        done += 1
        stats["nodes_made"] += 1
        stats["records"] += per_node
        stats["task_cpu_s"] += cpu
        stats["wall_s"] = time.perf_counter() - t0
        if progress is not None:
            progress(Progress(done * per_node, total * per_node, done, total,
                                  int(stats["records"]), stats["wall_s"], len(banks)))
        submit()

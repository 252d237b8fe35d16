"""Building a calibration surface against the bare batch integrator, measured in one run
(``bearing-ros bench-surface``; issue 22: "the records per second of the batch integrator on
the same machine within a factor 1.5, and it scales with Dask workers").

The grid: :data:`RPM` x :data:`LOADS_N` x :data:`CONDITIONS` (4 nodes of the paper's rig at
25.6 kHz, noise 1 m/s^2, the default :class:`~bearing_ros.analysis.calibration.
CalibrationSettings`: 512 records of 2.3 s per node). Measured:

- ``bare_records_per_s``: :func:`~bearing_ros.physics.batch.simulate_batch` on every record of
  the grid (their models, :func:`~bearing_ros.analysis.calibration.bank.node_cases`), in calls
  of :data:`BARE_CALL` records that it spreads over every core, in this process: records over
  wall time; ``bare_cpu_ms_per_record`` its CPU time per record (no noise, no indicators).
- per worker count ``w`` (1 up to ``workers``): ``build[w]``, the whole
  :func:`~bearing_ros.analysis.calibration.build.build_surface` of the grid on a fresh local
  cluster of ``w`` processes (start-up, kernel warm-up, the parts and the file included):
  ``records_per_s`` over its wall time, ``tasks_records_per_s`` over the tasks' wall
  (:func:`build_surface`'s ``wall_s``, from the first submission), ``task_cpu_ms_per_record``;
- ``build_vs_bare``: the bare records/s over the build's whole-process records/s at the most
  workers (target at most :data:`TARGET`), and ``tasks_vs_bare`` the same over the tasks' wall;
  ``cpu_vs_bare``: the tasks' CPU per record over the bare's;
- ``scaling``: the build's wall at 1 worker over that at the most workers.

Timings share the machine with whatever else runs on it; ``load_average`` is read at the start
and the end.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

RPM = (1500.0,)
LOADS_N = (1600.0, 2400.0)
CONDITIONS = ("normal", "outer")
BARE_CALL = 256
"""Records per bare :func:`simulate_batch` call (a call spreads its lock-step blocks over every
core; 256 records of 2.3 s hold about 240 MB)."""
TARGET = 1.5


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _point() -> Any:
    from ..analysis.calibration import OperatingPoint
    from ..physics.bearing import get_bearing

    return OperatingPoint(get_bearing("6206"), RPM[0], LOADS_N[0], 25600.0, noise_rms=1.0)


def bare(settings: Any) -> dict[str, float]:
    """The bare batch integrator on every record of the grid (see the module)."""
    from dataclasses import replace

    from ..analysis.calibration.bank import node_cases
    from ..physics.batch import simulate_batch
    from ..physics.warm import cache_kernels

    cache_kernels()
    point = _point()
    draws = settings.rig_draws(point.structure)
    models = [m for rpm in RPM for load in LOADS_N for c in CONDITIONS
              for m, _ in node_cases(replace(point, rpm=rpm, load_n=load), c, settings, draws)]
    duration = settings.windows * point.window_s
    simulate_batch(models[:2], 0.01, point.fs_hz)  # the kernel loaded
    t0, c0 = time.perf_counter(), _cpu_s()
    for lo in range(0, len(models), BARE_CALL):
        simulate_batch(models[lo:lo + BARE_CALL], duration, point.fs_hz,
                       settle_s=settings.settle_s, seed=settings.seed + lo)
    wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
    return {"records": len(models), "record_s": duration + settings.settle_s,
            "bare_records_per_s": len(models) / wall,
            "bare_cpu_ms_per_record": 1e3 * cpu / len(models)}


def build(settings: Any, workers: int, folder: Path) -> dict[str, float]:
    """The whole surface build of the grid on a local cluster of ``workers`` processes."""
    from ..analysis.calibration.build import build_surface

    t0 = time.perf_counter()
    _, stats = build_surface(_point(), settings, RPM, LOADS_N, folder / f"s{workers}.npz",
                             conditions=CONDITIONS, workers=workers)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "records_per_s": stats["records"] / wall,
            "tasks_wall_s": stats["wall_s"],
            "tasks_records_per_s": stats["records"] / stats["wall_s"],
            "task_cpu_ms_per_record": 1e3 * stats["task_cpu_s"] / stats["records"]}


def measure(workers: int = 2, settings: Any = None) -> dict[str, Any]:
    """Every figure of the module docstring (``workers``: the most worker processes;
    ``settings``: the calibration's, default :class:`CalibrationSettings`)."""
    from ..analysis.calibration import CalibrationSettings

    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    settings = settings or CalibrationSettings()
    result: dict[str, Any] = {"load_average_start": os.getloadavg()[0],
                              "nodes": len(RPM) * len(LOADS_N) * len(CONDITIONS),
                              "target": TARGET}
    result.update(bare(settings))
    result["build"] = {}
    with tempfile.TemporaryDirectory(prefix="bench-surface-") as folder:
        for w in range(1, workers + 1):
            result["build"][w] = build(settings, w, Path(folder))
    top = result["build"][workers]
    result["build_vs_bare"] = result["bare_records_per_s"] / top["records_per_s"]
    result["tasks_vs_bare"] = result["bare_records_per_s"] / top["tasks_records_per_s"]
    result["cpu_vs_bare"] = top["task_cpu_ms_per_record"] / result["bare_cpu_ms_per_record"]
    result["scaling"] = result["build"][1]["wall_s"] / top["wall_s"]
    result["target_met"] = result["build_vs_bare"] <= TARGET
    result["load_average_end"] = os.getloadavg()[0]
    return result


def text(result: dict[str, Any]) -> str:
    """The figures as lines for a terminal."""
    lines = [f"grid: {result['nodes']} nodes, {result['records']} records "
             f"(load average {result['load_average_start']:.1f} -> "
             f"{result['load_average_end']:.1f})",
             f"bare batch integrator, all cores: {result['bare_records_per_s']:.1f} records/s "
             f"({result['bare_cpu_ms_per_record']:.1f} CPU ms per record)"]
    for w, b in result["build"].items():
        lines.append(f"surface build, {w} worker{'s' if int(w) > 1 else ''}: "
                     f"{b['records_per_s']:.1f} records/s whole ({b['wall_s']:.1f} s), "
                     f"{b['tasks_records_per_s']:.1f} in the tasks, "
                     f"{b['task_cpu_ms_per_record']:.1f} CPU ms per record")
    lines.append(f"bare / build: {result['build_vs_bare']:.2f} whole, "
                 f"{result['tasks_vs_bare']:.2f} tasks, {result['cpu_vs_bare']:.2f} CPU per "
                 f"record (target <= {TARGET:g}: "
                 f"{'met' if result['target_met'] else 'not met'}); scaling 1 -> "
                 f"{max(result['build'])} workers x{result['scaling']:.2f}")
    return "\n".join(lines)

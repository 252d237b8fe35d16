"""Throughput, scaling and memory of ``bearing-ros dataset`` (``bearing-ros dataset --bench``).

The records: ``records`` one-second records at 25.6 kHz, conditions in turn, speeds from a fixed
set (:data:`SPEEDS`, so lock-step groups form), load, clearance, noise and sensor gain drawn
(:func:`bench_spec`), in shards of 64 records or fewer so that every worker has
``TASKS_PER_THREAD`` of them (:func:`shard_records`: 16 records at 64 records on two cores).
Measured side by side, in ``ROUNDS`` interleaved rounds (median taken), after untimed warm-up
runs on each cluster (on the CWRU rig too, so that the workers' warm-up of its kernels,
:class:`~bearing_ros.dataset.engine.WarmKernels`, is not in a timed run):

- ``bare``: :func:`~bearing_ros.physics.batch.simulate_batch` on the same records' models in one
  call, all cores, in this process: the integrator alone (no noise, indicators or files);
- ``dask``: the dataset engine, one single-threaded worker per core, everything (gain and noise,
  indicators, Parquet shards, manifest); ``dask_no_indicators``: the same without indicators
  (the engine's own cost over the integrator: noise, Parquet, Dask);
- ``dask_rig``: the engine, as ``dask``, on the CWRU rig file with its randomisation
  (:data:`RIG_CHANGES`: every record through the streaming simulator, the batch integrator
  having no rig variant), and ``dask_rig_no_indicators`` without indicators (as the transfer
  specs make them); ``dask_rig_vs_bare``, ``dask_rig_no_indicators_vs_bare`` against ``bare``,
  the issue's target being at least :data:`RIG_TARGET` (``rig_target_met``: either, in wall
  time as the issue counts it; ``rig_target_met_cpu_bound``: the same of the CPU-bound rates);
- ``one_worker``: the engine on one worker (``scaling`` = dask / one_worker);
- the other arrangement: ``one_worker_all_cores`` (one worker whose batch integrator spreads each
  shard's blocks over every core) and ``all_cores_each`` (a worker per core, each integrator on
  every core: oversubscribed).

Rates are records per second of wall time of the whole call (planning, manifest and card
included; cluster start-up not). ``dask_share_*``: where the ``dask`` run's worker time went
(simulating, indicators, writing; and the share of worker-thread time outside any task),
``*_cpu_ms_per_record`` the CPU time per record (the workers', or this process's for ``bare``),
``*_cpu_share_of_wall`` the share of their task time the workers had a core (below 1: other
processes had it) and ``*_share_outside_tasks`` the share of worker-thread time outside any
task. ``cpu_bound_*``: what the CPU times give with the cores to themselves (cores x the run's
own share of worker time in tasks / CPU time per record; the bare integrator's threads taken as
perfect), and ``scaling_cpu_bound`` the same for two workers over one, beside the measured
``scaling``: on a shared machine the wall-clock figures measure the neighbours too.
Memory (``memory_records``, 0 to skip): the peak resident set of the workers of a fresh
two-worker cluster after a run of :data:`MEMORY_SMALL` and one of ``memory_records`` short
records (:data:`MEMORY_DURATION_S`, no indicators), and of this process.
``load_before``/``load_after``: the 1-minute load average.
"""

from __future__ import annotations

import functools
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import yaml

from ..dataset.engine import TASKS_PER_THREAD, build, connect
from ..dataset.plan import plan
from ..dataset.shard import record_model, run_shard
from ..dataset.spec import QUANTITIES, Spec, parse_spec
from ..defaults import FS_HZ
from ..physics.bearing import get_bearing

SPEEDS = (1200.0, 1500.0, 1800.0)
ROUNDS = 2
MEMORY_SMALL = 1000
MEMORY_DURATION_S = 0.02
RIG_CHANGES: dict[str, Any] = {"rig": "cwru_drive_end", "bearing": "6205",
                               "mode_freq_scale": [0.8, 1.25], "mode_zeta_scale": [0.5, 2.0],
                               "daq_noise_scale": [0.3, 3.0], "surface_scale": [0.3, 3.0]}
"""The ``dask_rig`` records: the benchmark's on the CWRU rig, its modes, surface and DAQ noise
drawn."""
RIG_TARGET = 0.4
"""Issue 23: a dataset on rig files at least this share of the bare integrator's records/s."""


def shard_records(records: int, cores: int) -> int:
    """The benchmark's shard size: 64 records, fewer (a multiple of 16, at least 16) where
    ``records`` would not give every one of ``cores`` workers :data:`~bearing_ros.dataset.engine.
    TASKS_PER_THREAD` shards (one shard of 64 records keeps one worker busy, the other idle)."""
    return max(16, min(64, records // (TASKS_PER_THREAD * cores) // 16 * 16))


def bench_spec(records: int, **changes: Any) -> Spec:
    """The benchmark's spec (see the module docstring)."""
    data = {"records": records, "duration_s": 1.0, "fs_hz": FS_HZ, "seed": 1,
            "conditions": ["normal", "outer", "inner"], "rpm": {"choice": list(SPEEDS)},
            "load_n": [800, 3200], "clearance_um": [0, 60], "noise_rms": [0.05, 0.5],
            "sensor_gain": [0.9, 1.1], "shard_records": 64, **changes}
    return parse_spec(data, yaml.safe_dump(data))


def _bare(spec: Spec, split: dict[str, list[float]]) -> float:
    """Records per second of the bare batch integrator; its CPU time per record into
    ``split``."""
    from ..physics.batch import simulate_batch

    t0, cpu0 = time.perf_counter(), time.process_time()
    the_plan = plan(spec)
    bearing = get_bearing(spec.bearing)
    models = [record_model(bearing, str(the_plan.condition[r]),
                           {q: float(the_plan.values[q][r]) for q in QUANTITIES},
                           profile=str(the_plan.profile[r]))
              for r in range(len(the_plan))]
    simulate_batch(models, spec.duration_s, spec.fs_hz, settle_s=spec.settle_s)
    split.setdefault("cpu_ms_per_record", []).append(
        1e3 * (time.process_time() - cpu0) / len(models))
    return len(models) / (time.perf_counter() - t0)


def _engine(spec: Spec, client: Any, task: Callable = run_shard,
            split: dict[str, list[float]] | None = None) -> float:
    """Records per second of one :func:`build`; ``split`` collects the share of the tasks' time
    spent in each phase, and of the wall time outside the tasks (planning, manifest, Dask)."""
    out = Path(tempfile.mkdtemp(prefix="bearing-ros-bench-"))
    try:
        t0 = time.perf_counter()
        result = build(spec, out / "ds", client=client, task=task)
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(out, ignore_errors=True)
    if split is not None:
        phases = {k: v for k, v in result.task_seconds.items() if k != "cpu_s"}
        busy = sum(phases.values())
        for key, value in phases.items():
            split.setdefault(f"share_{key[:-2]}", []).append(value / busy)
        split.setdefault("share_outside_tasks", []).append(
            max(0.0, 1 - busy / (wall * result.threads)))
        split.setdefault("cpu_ms_per_record", []).append(
            1e3 * result.task_seconds["cpu_s"] / spec.n_records)
        split.setdefault("cpu_share_of_wall", []).append(result.task_seconds["cpu_s"] / busy)
    return spec.n_records / wall


def _peak_rss_mb() -> float:
    """This process's peak resident set, MB: ``VmHWM`` of /proc (``ru_maxrss`` would carry the
    parent's peak into a spawned worker)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    raise OSError("no VmHWM in /proc/self/status")


def worker_peak_rss_mb(records: int) -> float:
    """Peak RSS (MB) of the workers of a fresh two-worker cluster after one run."""
    spec = bench_spec(records, duration_s=MEMORY_DURATION_S, settle_s=0.0, indicators=False)
    with connect(workers=2) as client:
        _engine(spec, client)
        return max(client.run(_peak_rss_mb).values())


def measure(records: int = 256, memory_records: int = 100_000) -> dict[str, Any]:
    """Every figure of the module docstring, in one run."""
    from ..physics.batch import usable_cores

    cores = usable_cores()
    shards = {"shard_records": shard_records(records, cores)}
    full, plain = bench_spec(records, **shards), bench_spec(records, indicators=False, **shards)
    rigged = bench_spec(records, **shards, **RIG_CHANGES)
    rigged_plain = bench_spec(records, indicators=False, **shards, **RIG_CHANGES)
    together = functools.partial(run_shard, together=True)
    result: dict[str, Any] = {"records": records, "duration_s": full.duration_s,
                              "fs_hz": full.fs_hz, "cores": cores,
                              "shard_records": full.shard_records,
                              "load_before": os.getloadavg()[0]}
    rates: dict[str, list[float]] = {}
    splits: dict[str, dict[str, list[float]]] = {
        name: {} for name in ("bare", "dask", "dask_no_indicators", "dask_rig",
                              "dask_rig_no_indicators", "one_worker")}
    with connect(workers=cores) as many, connect(workers=1) as one:
        runs: dict[str, Callable[[], float]] = {
            "bare": lambda: _bare(full, splits["bare"]),
            "dask": lambda: _engine(full, many, split=splits["dask"]),
            "dask_no_indicators": lambda: _engine(plain, many,
                                                  split=splits["dask_no_indicators"]),
            "dask_rig": lambda: _engine(rigged, many, split=splits["dask_rig"]),
            "dask_rig_no_indicators": lambda: _engine(rigged_plain, many,
                                                      split=splits["dask_rig_no_indicators"]),
            "one_worker": lambda: _engine(full, one, split=splits["one_worker"]),
            "one_worker_all_cores": lambda: _engine(full, one, together),
            "all_cores_each": lambda: _engine(full, many, together),
        }
        warm = bench_spec(16, duration_s=0.25)
        _engine(warm, many)
        _engine(warm, one)
        _engine(bench_spec(16, duration_s=0.25, **RIG_CHANGES), many)
        for _ in range(ROUNDS):
            for name, run in runs.items():
                rates.setdefault(name, []).append(run())
    for name, values in rates.items():
        result[f"{name}_records_per_s"] = statistics.median(values)
    for run, split in splits.items():
        for name, values in split.items():
            if run == "dask" or name.startswith("cpu") or name == "share_outside_tasks":
                result[f"{run}_{name}"] = statistics.median(values)
    # with the cores to itself: cores x share of worker time in tasks / CPU time per record
    # (the bare integrator: cores / its CPU time per record, taking its threads as perfect)
    cpu = {run: result[f"{run}_cpu_ms_per_record"] / 1e3 for run in splits}
    busy = {run: 1 - result[f"{run}_share_outside_tasks"] for run in splits if run != "bare"}
    result["cpu_bound_bare_records_per_s"] = cores / cpu["bare"]
    for run in ("dask", "dask_no_indicators", "dask_rig", "dask_rig_no_indicators"):
        result[f"cpu_bound_{run}_records_per_s"] = cores * busy[run] / cpu[run]
    result["scaling_cpu_bound"] = cores * busy["dask"] * cpu["one_worker"] / cpu["dask"]
    bare = result["bare_records_per_s"]
    result["dask_vs_bare"] = result["dask_records_per_s"] / bare
    result["dask_no_indicators_vs_bare"] = result["dask_no_indicators_records_per_s"] / bare
    for run in ("dask_rig", "dask_rig_no_indicators"):
        result[f"{run}_vs_bare"] = result[f"{run}_records_per_s"] / bare
    result["rig_target_met"] = max(result["dask_rig_vs_bare"],
                                   result["dask_rig_no_indicators_vs_bare"]) >= RIG_TARGET
    result["rig_target_met_cpu_bound"] = max(
        result[f"cpu_bound_{run}_records_per_s"] for run in ("dask_rig", "dask_rig_no_indicators")
    ) >= RIG_TARGET * result["cpu_bound_bare_records_per_s"]
    result["scaling"] = result["dask_records_per_s"] / result["one_worker_records_per_s"]
    result["load_after"] = os.getloadavg()[0]
    if memory_records:
        result["memory_small_records"] = MEMORY_SMALL
        result["memory_large_records"] = memory_records
        result["worker_peak_rss_mb_small"] = worker_peak_rss_mb(MEMORY_SMALL)
        result["worker_peak_rss_mb_large"] = worker_peak_rss_mb(memory_records)
        result["client_peak_rss_mb"] = _peak_rss_mb()
    return result

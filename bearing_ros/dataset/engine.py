"""Making a dataset on Dask distributed: a local cluster sized to the machine, or a running
``dask scheduler`` anywhere.

Each shard is one task (:func:`~bearing_ros.dataset.shard.run_shard`); workers write their shards
straight into the dataset directory, so on several hosts that directory must be on a filesystem
every worker sees at the same path. The arrangement: one single-threaded worker process per core,
each task running its lock-step blocks one at a time (a block is one kernel call, so the batch
integrator runs it in the calling thread): the integrator, the indicators and the Parquet writing
of different shards overlap, and nothing is oversubscribed. ``bearing-ros dataset --bench``
measures it against one worker whose integrator uses every core.

At most a few tasks per worker thread are in flight (:data:`TASKS_PER_THREAD`), so the client's
and scheduler's memory does not grow with the number of records, and a worker holds one shard at
a time. A failing task is retried (``retries``), then reported by record id once every other shard
is done; finished shards stay on disk for ``resume``. Workers load the compiled kernels from
numba's cache when they join (:class:`WarmKernels`: the rig variant too for a spec whose rigs
have sources or a chain), so that every worker, and a resumed run's, runs the same machine code
and a record is the same bytes whichever made it; with indicators, they run the analysis once on
a synthetic record then too, so that its kernels load at start-up, not in a worker's first shard.
"""

from __future__ import annotations

import contextlib
import logging
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import dask
import numpy as np
from distributed import WorkerPlugin

from ..physics.warm import PAPER_RIG, PARTS, cache_kernels, exercise
from . import layout
from .layout import DatasetError
from .plan import Plan, plan
from .rigs import realism_on
from .shard import Settings, ShardTask, code_hash, run_shard
from .spec import Spec, check_dtype

TASKS_PER_THREAD = 2
"""Tasks in flight per worker thread (one running, one queued)."""
DEFAULT_RETRIES = 2
CONNECT_TIMEOUT_S = 10.0
NANNY_UNSET = ("MALLOC_TRIM_THRESHOLD_",)
"""Variables of Dask's ``distributed.nanny.pre-spawn-environ`` the local workers do without
(:func:`connect`)."""


def kernel_parts(settings: Settings) -> tuple[str, ...]:
    """The kernel parts (:data:`~bearing_ros.physics.warm.PARTS`) a run's records call: the
    paper rig's, and the rig variant where a rig has sources or a chain."""
    return PARTS if any(realism_on(rig) for rig in settings.rigs) else PAPER_RIG


def warm_up(parts: tuple[str, ...] = PAPER_RIG, analysis: Settings | None = None) -> None:
    """Load the kernels of ``parts`` from numba's cache (compiled there first if need be, see
    :func:`~bearing_ros.physics.warm.cache_kernels`) and the analysis's modules; with
    ``analysis`` (the run's settings), also run the indicators once on a synthetic one-second
    record at its rate, of its bearing (:func:`warm_analysis`)."""
    from ..analysis import diagnostics  # noqa: F401 - SciPy's FFT and signal modules

    cache_kernels(parts)
    for part in parts:
        exercise(part)
    if analysis is not None:
        warm_analysis(analysis)


def warm_analysis(settings: Settings) -> None:
    """The indicators of a synthetic record (white noise and impacts at the outer race's rate
    ringing at 0.3 fs; 1 s at ``settings.fs_hz``, 1800 rpm, ``settings.bearing``), and pyarrow's
    Parquet writer imported: the analysis's compiled kernels (cached by numba, the same bits
    compiled or loaded) load here once, not in a worker's first shard."""
    import pyarrow.parquet  # noqa: F401 - what the first shard would import

    from ..analysis.diagnostics import analyze
    from ..physics.bearing import fault_frequencies, get_bearing

    bearing, fs, rpm = get_bearing(settings.bearing), settings.fs_hz, 1800.0
    n = int(round(fs))
    impacts = np.zeros(n)
    impacts[(np.arange(0.0, 1.0, 1.0 / fault_frequencies(bearing, rpm).bpfo_hz) * fs)
            .astype(int)] = 1.0
    t = np.arange(int(0.005 * fs)) / fs
    ring = np.exp(-600.0 * t) * np.sin(2 * np.pi * 0.3 * fs * t)
    x = np.convolve(impacts, ring)[:n] + 0.1 * np.random.default_rng(0).standard_normal(n)
    analyze(x, fs, bearing, rpm)


class WarmKernels(WorkerPlugin):
    """Worker plugin: :func:`warm_up` of ``parts`` (and the analysis, with ``analysis``) on
    every worker when it joins; one name per ``parts`` and analysis or none, so that a worker
    that warmed the paper rig's parts for one run warms the rig variant for the next."""

    def __init__(self, parts: tuple[str, ...] = PAPER_RIG,
                 analysis: Settings | None = None) -> None:
        self.parts, self.analysis = parts, analysis
        self.name = "-".join(("bearing-ros-warm-kernels", *parts)) + \
            (f"-analysis-{analysis.bearing}-{analysis.fs_hz:g}" if analysis else "")

    def setup(self, worker: Any) -> None:
        warm_up(self.parts, self.analysis)


@dataclass
class Progress:
    """Where a run is: records and shards done (those found done on disk included)."""

    records_done: int
    records_total: int
    shards_done: int
    shards_total: int
    records_new: int
    elapsed_s: float
    shard: int | None = None

    @property
    def rate(self) -> float:
        """Records made per second in this run."""
        return self.records_new / self.elapsed_s if self.elapsed_s > 0 else 0.0

    @property
    def eta_s(self) -> float:
        rate = self.rate
        return (self.records_total - self.records_done) / rate if rate > 0 else float("nan")


@dataclass
class BuildResult:
    """What a run did.

    Attributes:
        out_dir: the dataset directory.
        records, shards: the dataset's totals.
        made_records, made_shards: made by this run (the rest were verified on disk).
        redone: shards found on disk but broken, made again (shard -> reason).
        unhashed: shards kept that had no recorded SHA-256 (a dataset made before hashes were
            kept): checked by identity, page checksums and lengths only; recorded now.
        seconds: wall time from the first task to the last, s.
        workers, threads: of the cluster.
        task_seconds: summed over the tasks, wall time spent simulating, on the indicators
            and writing, and CPU time (keys of :func:`~bearing_ros.dataset.shard.run_shard`'s
            summary).
    """

    out_dir: Path
    records: int
    shards: int
    made_records: int
    made_shards: int
    redone: dict[int, str] = field(default_factory=dict)
    unhashed: int = 0
    seconds: float = 0.0
    workers: int = 0
    threads: int = 0
    task_seconds: dict[str, float] = field(default_factory=dict)

    @property
    def records_per_s(self) -> float:
        return self.made_records / self.seconds if self.seconds > 0 else 0.0


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A Dask client: of the scheduler at ``scheduler``, or of a local cluster of ``workers``
    single-threaded worker processes (default: one per usable core).

    The local workers keep glibc's own allocator settings: Dask's nannies otherwise set
    ``MALLOC_TRIM_THRESHOLD_`` (:data:`NANNY_UNSET`), which also fixes glibc's mmap threshold at
    128 KiB, so that every array of a record (200 kB per second at 25.6 kHz) is mapped afresh and
    unmapped when freed: its pages fault in again each time, and the indicators took 1.7 times the
    CPU of the same analysis in a plain process (same results; measured in docs/benchmarks.md).

    Raises:
        DatasetError: when the scheduler cannot be reached, or for ``workers`` < 1.
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        if workers is not None:
            raise DatasetError("--workers sizes the local cluster; with --scheduler the "
                               "cluster's own workers run")
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            raise DatasetError(f"cannot reach the Dask scheduler at {scheduler} "
                               f"({type(exc).__name__})") from None
        try:
            yield client
        finally:
            client.close()
        return
    from ..physics.batch import usable_cores

    n = usable_cores() if workers is None else workers
    if n < 1:
        raise DatasetError(f"--workers must be at least 1, got {n}")
    unset = {f"distributed.nanny.pre-spawn-environ.{name}": None for name in NANNY_UNSET}
    with dask.config.set(unset), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                         silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def settings_for(spec: Spec, dtype: str) -> Settings:
    return Settings(spec.bearing, spec.fs_hz, spec.duration_s, spec.settle_s, check_dtype(dtype),
                    spec.indicators, spec.fingerprint(), code_hash(),
                    tuple(r.rig for r in spec.rigs))


def shard_task(the_plan: Plan, k: int, out_dir: Path, settings: Settings) -> ShardTask:
    ids = the_plan.shards[k]  # the directory resolved, never the shard's own name (a link)
    return ShardTask(k, str(out_dir.resolve() / the_plan.shard_name(k)), ids,
                     the_plan.condition[ids], the_plan.seed[ids],
                     {q: v[ids] for q, v in the_plan.values.items()},
                     tuple(the_plan.units[k]), settings, the_plan.rig[ids],
                     the_plan.profile[ids])


def id_ranges(ids: np.ndarray) -> str:
    """``0-15, 32, 40-47``: sorted record ids as ranges."""
    ids = np.sort(ids)
    parts, start = [], 0
    for k in range(1, ids.size + 1):
        if k == ids.size or ids[k] != ids[k - 1] + 1:
            a, b = int(ids[start]), int(ids[k - 1])
            parts.append(f"{a}" if a == b else f"{a}-{b}")
            start = k
    return ", ".join(parts)


def build(spec: Spec, out_dir: str | Path, *, client: Any = None, scheduler: str | None = None,
          workers: int | None = None, resume: bool = False, dtype: str = "float32",
          retries: int = DEFAULT_RETRIES, progress: Callable[[Progress], None] | None = None,
          task: Callable[[ShardTask], dict] = run_shard) -> BuildResult:
    """Make the dataset of ``spec`` in ``out_dir``.

    Args:
        client: a Dask client to use (else one from ``scheduler``/``workers``, see
            :func:`connect`).
        resume: take a directory holding this dataset: verify its shards, make the rest.
        dtype: of the signal columns, ``float32`` or ``float64``.
        retries: further tries of a failed task.
        progress: called after every shard.
        task: the function a worker runs per shard (the default writes it); its summary
            holds the file's ``sha256`` (:func:`~bearing_ros.dataset.shard.run_shard`).

    Raises:
        DatasetError: for a directory that may not be written (before any work), or, after every
            other shard is done, for shards that failed every try (naming their record ids).
    """
    out_dir = Path(out_dir)
    settings = settings_for(spec, dtype)
    the_plan = plan(spec)
    existing = layout.prepare(out_dir, the_plan, settings, resume)
    cache_kernels(kernel_parts(settings))  # here once, not by every local worker at once
    layout.start(out_dir, spec)
    pending = [k for k in range(len(the_plan.shards)) if k not in existing.verified]
    result = BuildResult(out_dir, len(the_plan), len(the_plan.shards), 0, 0, existing.redo,
                         len(existing.unhashed))
    digests = dict(existing.verified)
    if pending:
        layout.record_hashes(out_dir, the_plan, digests)
        with contextlib.ExitStack() as stack:
            if client is None:
                client = stack.enter_context(connect(scheduler, workers))
            _run(client, the_plan, pending, out_dir, settings, retries, progress, task, result,
                 digests)
    layout.finish(out_dir, the_plan, settings, digests)
    return result


def _run(client: Any, the_plan: Plan, pending: list[int], out_dir: Path, settings: Settings,
         retries: int, progress: Callable[[Progress], None] | None,
         task: Callable[[ShardTask], dict], result: BuildResult,
         digests: dict[int, str]) -> None:
    from distributed import as_completed

    client.register_plugin(WarmKernels(kernel_parts(settings),
                                       settings if settings.indicators else None))
    threads = client.nthreads()
    result.workers, result.threads = len(threads), sum(threads.values())
    run_id = uuid.uuid4().hex[:8]
    queue = iter(pending)
    futures: dict[str, int] = {}
    window = as_completed()

    def submit() -> None:
        k = next(queue, None)
        if k is not None:
            future = client.submit(task, shard_task(the_plan, k, out_dir, settings),
                                   key=f"bearing-ros-shard-{k:05d}-{run_id}", retries=retries)
            futures[future.key] = k
            window.add(future)

    done_records = sum(the_plan.shards[k].size for k in range(len(the_plan.shards))
                       if k not in pending)
    done_shards = len(the_plan.shards) - len(pending)
    for _ in range(max(2, TASKS_PER_THREAD * result.threads)):
        submit()
    failed: list[tuple[int, str]] = []
    t0 = time.perf_counter()
    for future in window:
        k = futures.pop(future.key)
        if future.status == "finished":
            n = int(the_plan.shards[k].size)
            done_records += n
            done_shards += 1
            result.made_records += n
            result.made_shards += 1
            summary = future.result()
            digests[k] = summary["sha256"]
            layout.record_hashes(out_dir, the_plan, digests)
            for key, value in summary.items():
                if key.endswith("_s"):
                    result.task_seconds[key] = result.task_seconds.get(key, 0.0) + value
        else:
            exc = future.exception()
            failed.append((k, f"{type(exc).__name__}: {exc}"))
        future.release()
        result.seconds = time.perf_counter() - t0
        if progress is not None:
            progress(Progress(done_records, len(the_plan), done_shards, len(the_plan.shards),
                              result.made_records, result.seconds, k))
        submit()
    if failed:
        ids = np.concatenate([the_plan.shards[k] for k, _ in failed])
        raise DatasetError(
            f"{len(failed)} shard(s) failed after {retries + 1} tries, records {id_ranges(ids)} "
            f"(first: {failed[0][1]}); {done_shards} of {len(the_plan.shards)} shards are done "
            f"and kept in {out_dir}: fix the cause and run again with --resume")

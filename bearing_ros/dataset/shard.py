"""One shard: simulate its records, add sensor gain and noise, compute the indicators, write
Parquet; and check a shard on disk.

This is what a Dask task runs (:func:`run_shard`); it needs nothing but its
:class:`ShardTask`, so any worker anywhere gives the same bytes. A record's signal is::

    out = sensor_gain * a + noise_rms * n

with ``a`` the simulated sensor acceleration (m/s^2, lock-step blocks through
:func:`~bearing_ros.physics.batch.simulate_batch`, lone records and those with cage slip or a
rig file's sources and chain or a varying speed (:func:`record_speed`) through
:func:`~bearing_ros.physics.integrator.simulate` seeded with the record's seed, with the rig's
realism scaled by the record's factors, :func:`~bearing_ros.dataset.rigs.scaled_realism`; a
rig's own sensor gain multiplies ``sensor_gain``) and ``n`` white Gaussian noise from
:func:`~bearing_ros.physics.rig.noise_generator` (``SeedSequence((seed, NOISE_STREAM))``), a
stream apart from the integrator's. The indicators are those the monitor computes
(:func:`~bearing_ros.analysis.diagnostics.analyze` with the default settings) on the vertical
axis ``y`` as stored; on a run-up or coast-down with the record's speed as its speed channel
(:func:`record_rpm`: the envelopes over shaft angle).

A shard is written to a temporary name, flushed to disk and renamed, with Parquet page checksums
and its identity (spec fingerprint, code hash, dtype, record ids) in the file's metadata, so a
killed run leaves whole shards or none, and :func:`verify_shard` can tell a good one; the
SHA-256 of its bytes goes back to the client, which records it (:mod:`.layout`), so that a shard
rewritten later, even with valid metadata, is told apart.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.calibration import source_hash
from ..analysis.diagnostics import analyze, feature_names
from ..analysis.diagnostics_config import DiagnosticsConfig
from ..io.files import replacing
from ..io.stream import CHANNELS
from ..physics.bearing import Bearing, get_bearing
from ..physics.model import OPERATING_LIMITS, Model, Operating, Structure
from ..physics.rig import Rig, noise_generator, sensor_output
from ..physics.speed import SpeedProfile
from .plan import Unit
from .rigs import realism_on, scaled_realism
from .spec import STRUCTURE_QUANTITIES

FORMAT = 1
"""Version of the shard and manifest layout."""
META_KEY = b"bearing_ros.dataset"
"""Parquet key-value metadata entry holding a file's identity (JSON)."""
FAULT_COLUMNS = ("fault_call", "fault_confidence")
"""The monitor's fault call on the record and its confidence, beside the indicators."""
SIGNAL_COLUMNS = CHANNELS
"""Signal columns, one list per record: ``x``, ``y`` (m/s^2)."""
CHECK_BATCH_ROWS = 16
"""Rows read at a time when a shard is verified (bounds memory)."""
SOURCES = ("bearing_ros.dataset.plan", "bearing_ros.dataset.shard")
"""The modules a record is made by: their files and every module they import (the model, the
integrator, the analysis; :func:`~bearing_ros.analysis.calibration.key.source_files`) are
hashed into every shard's identity."""


def code_hash() -> str:
    """Hash of :data:`SOURCES` and the NumPy, SciPy and numba versions (this process's)."""
    return source_hash(SOURCES)


class ShardError(ValueError):
    """A shard on disk that is missing, unreadable or not the one planned (one line)."""


@dataclass(frozen=True)
class Settings:
    """What every shard of a run shares.

    Attributes:
        bearing: catalogue name.
        fs_hz, duration_s, settle_s: sample rate (Hz), record length and discarded start (s).
        dtype: ``float32`` or ``float64`` of the signal columns.
        indicators: whether the indicator columns are computed.
        fingerprint: the spec's :meth:`~bearing_ros.dataset.spec.Spec.fingerprint`.
        code: hash of the source files the records depend on.
        rigs: the spec's rig files' rigs (empty: none).
    """

    bearing: str
    fs_hz: float
    duration_s: float
    settle_s: float
    dtype: str
    indicators: bool
    fingerprint: str
    code: str
    rigs: tuple[Rig, ...] = ()

    def identity(self) -> dict[str, Any]:
        """What a shard's metadata must match to belong to this run."""
        return {"format": FORMAT, "fingerprint": self.fingerprint, "code": self.code,
                "dtype": self.dtype}


@dataclass(frozen=True)
class ShardTask:
    """One shard's work: its rows (arrays in row order) and where it goes.

    Attributes:
        index: shard number.
        path: absolute path of the shard file (on a filesystem every worker sees).
        record_id, condition, seed: per row.
        values: quantity -> per-row values.
        units: lock-step blocks and single records over the rows.
        settings: the run's settings.
        rig: per row, the index of its rig in ``settings.rigs`` (None: no rigs).
        profile: per row, its spall profile (None: the model's default).
    """

    index: int
    path: str
    record_id: np.ndarray
    condition: np.ndarray
    seed: np.ndarray
    values: dict[str, np.ndarray]
    units: tuple[Unit, ...]
    settings: Settings
    rig: np.ndarray | None = None
    profile: np.ndarray | None = None


@functools.lru_cache(maxsize=4)
def _bearing(name: str) -> Bearing:
    return get_bearing(name)


def record_model(bearing: Bearing, condition: str, values: dict[str, float],
                 structure: Structure = Structure(),
                 profile: str = Operating.defect_profile) -> Model:
    """The model of one record from its condition, quantity values and spall profile
    (``structure``: the rig's, whose switches the record keeps)."""
    operating = Operating(condition=condition, defect_profile=profile,
                          **{q: values[q] for q in OPERATING_LIMITS})
    return Model(bearing, replace(structure, **{q: values[q] for q in STRUCTURE_QUANTITIES}),
                 operating)


def record_speed(rpm: float, rpm_end_ratio: float, start_s: float, duration_s: float
                 ) -> SpeedProfile | None:
    """The shaft speed of a record on the simulation's clock: ``rpm`` (rev/min) until its first
    sample at ``start_s`` (s; the settling before it), linear to ``rpm * rpm_end_ratio`` at its
    end ``duration_s`` later, constant after; None for a steady record (ratio 1)."""
    if rpm_end_ratio == 1.0:
        return None
    return SpeedProfile((start_s, start_s + duration_s), (rpm, rpm * rpm_end_ratio))


def record_rpm(rpm: float, rpm_end_ratio: float, duration_s: float, fs_hz: float) -> np.ndarray:
    """The shaft speed at every sample of a stored record (rev/min; sample k at k / fs_hz s after
    the first), from its manifest's ``rpm``, ``rpm_end_ratio``, ``duration_s`` and ``fs_hz``."""
    t = np.arange(int(round(duration_s * fs_hz))) / fs_hz
    profile = record_speed(rpm, rpm_end_ratio, 0.0, duration_s)
    return np.full(t.size, float(rpm)) if profile is None else profile.rpm_at(t)


def speed_channel(rpm: float, rpm_end_ratio: float, duration_s: float, fs_hz: float
                  ) -> np.ndarray | None:
    """What :func:`~bearing_ros.analysis.diagnostics.analyze` takes as ``shaft_hz`` for a record
    (:func:`record_rpm` in rev/s) at ``fs_hz``; None for a steady record, judged at ``rpm``."""
    return None if rpm_end_ratio == 1.0 else record_rpm(rpm, rpm_end_ratio, duration_s,
                                                        fs_hz) / 60.0


def add_sensor(a: np.ndarray, seed: int, sensor_gain: float, noise_rms: float) -> np.ndarray:
    """``sensor_gain * a`` plus the record's white noise of RMS ``noise_rms`` (m/s^2), (2, n):
    the rig's sensor (:func:`~bearing_ros.physics.rig.sensor_output`) with its noise stream."""
    return sensor_output(a, sensor_gain, noise_rms, noise_generator(seed))


def simulate_rows(task: ShardTask, together: bool = False) -> np.ndarray:
    """Sensor output of every row, (2, rows, n) float64, m/s^2 (gain and noise included).

    Each lock-step block is one :func:`~bearing_ros.physics.batch.simulate_batch` call, which
    runs it in the calling thread; ``together`` passes all of them in one call instead, so that
    the batch integrator spreads them over every core (the other arrangement the benchmark
    measures)."""
    from ..physics.batch import simulate_batch  # numba: only on the worker
    from ..physics.integrator import simulate

    s = task.settings
    bearing = _bearing(s.bearing)
    count = task.record_id.size
    n = int(round(s.duration_s * s.fs_hz))
    out = np.empty((len(CHANNELS), count, n))
    row_values = [{q: float(v[k]) for q, v in task.values.items()} for k in range(count)]
    rigs = [s.rigs[int(task.rig[k])] if s.rigs else Rig() for k in range(count)]
    profiles = [Operating.defect_profile if task.profile is None else str(task.profile[k])
                for k in range(count)]
    models = [record_model(bearing, str(task.condition[k]), row_values[k], rigs[k].structure,
                           profiles[k]) for k in range(count)]

    def put(k: int, a: np.ndarray, rig_gain: float) -> None:
        out[:, k] = add_sensor(a, int(task.seed[k]), row_values[k]["sensor_gain"] * rig_gain,
                               row_values[k]["noise_rms"])

    blocks = [list(range(u.start, u.stop)) for u in task.units if u.lockstep]
    if together and blocks:
        blocks = [[k for block in blocks for k in block]]
    for rows in blocks:
        signals = simulate_batch([models[k] for k in rows], s.duration_s, s.fs_hz,
                                 settle_s=s.settle_s)
        for k, a in zip(rows, signals):
            put(k, a, rigs[k].sensor_gain)
    for unit in task.units:
        for k in range(unit.start, unit.stop) if not unit.lockstep else ():
            rig = rigs[k]
            realism = scaled_realism(rig.realism, row_values[k]) if realism_on(rig) else None
            start = int(round(s.settle_s * s.fs_hz)) / s.fs_hz
            speed = record_speed(row_values[k]["rpm"], row_values[k]["rpm_end_ratio"], start,
                                 s.duration_s)
            put(k, simulate(models[k], s.duration_s, s.fs_hz, settle_s=s.settle_s,
                            seed=int(task.seed[k]), cage_slip=row_values[k]["cage_slip"],
                            rpm_profile=speed, realism=realism, sensor_gain=rig.sensor_gain),
                1.0)
    return out


def indicator_rows(y: np.ndarray, task: ShardTask) -> dict[str, list]:
    """The monitor's indicators and fault call of every row's ``y`` (as stored)."""
    s = task.settings
    bearing = _bearing(s.bearing)
    columns: dict[str, list] = {name: [] for name in feature_names() + FAULT_COLUMNS}
    config = DiagnosticsConfig()
    for k in range(y.shape[0]):
        rpm, ratio = float(task.values["rpm"][k]), float(task.values["rpm_end_ratio"][k])
        analysis = analyze(y[k].astype(np.float64), s.fs_hz, bearing, rpm, config,
                           shaft_hz=speed_channel(rpm, ratio, s.duration_s, s.fs_hz))
        for name in feature_names():
            columns[name].append(float(analysis.features[name]))
        columns["fault_call"].append(analysis.decision.fault)
        columns["fault_confidence"].append(float(analysis.decision.confidence))
    return columns


def shard_table(task: ShardTask, signals: np.ndarray) -> Any:
    """The shard as a pyarrow Table: record_id, x, y (lists) and the indicator columns."""
    import pyarrow as pa

    s = task.settings
    rows, n = signals.shape[1], signals.shape[2]
    stored = signals.astype(s.dtype)
    offsets = pa.array(np.arange(0, rows * n + 1, n, dtype=np.int32))
    columns: dict[str, Any] = {"record_id": pa.array(task.record_id, pa.int64())}
    for c, name in enumerate(SIGNAL_COLUMNS):
        columns[name] = pa.ListArray.from_arrays(offsets, pa.array(stored[c].reshape(-1)))
    if s.indicators:
        columns.update(indicator_rows(stored[CHANNELS.index("y")], task))
    identity = {**s.identity(), "shard": task.index,
                "record_ids": [int(r) for r in task.record_id]}
    return pa.table(columns).replace_schema_metadata({META_KEY: json.dumps(identity)})


def write_table(table: Any, path: Path) -> str:
    """Write a Parquet file atomically (:func:`~bearing_ros.io.files.replacing`: a new
    temporary file beside it, flushed to disk, renamed; never written through a link); the
    SHA-256 of its bytes (hex).

    Signal columns without dictionary, byte-stream-split and zstd (about 15 % smaller than
    plain floats at the same speed); page checksums on.
    """
    import pyarrow.parquet as pq

    split = [f"{name}.list.element" for name in SIGNAL_COLUMNS if name in table.column_names]
    with replacing(path) as handle:
        pq.write_table(table, handle, compression="zstd",
                       use_dictionary=[c for c in table.column_names if c not in split
                                       and c not in SIGNAL_COLUMNS],
                       use_byte_stream_split=split or False, write_page_checksum=True)
        handle.flush()
        handle.seek(0)
        return hashlib.file_digest(handle, "sha256").hexdigest()


def file_sha256(path: Path) -> str:
    """SHA-256 of a file's bytes (hex), as :func:`write_table` returns it."""
    with path.open("rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def run_shard(task: ShardTask, together: bool = False) -> dict[str, Any]:
    """Simulate, analyse and write one shard; a summary for the client (``together``: see
    :func:`simulate_rows`).

    Returns:
        ``{"shard", "records", "pid", "sha256", "simulate_s", "indicators_s", "write_s",
        "cpu_s"}``: the SHA-256 of the file written, the wall time spent integrating (gain and
        noise included), on the indicators (and the table), writing, and the CPU time of the
        whole task.

    Raises:
        RuntimeError: for a worker of other code, or a shard folder that is not where the
            client resolved it (a link put in its path since).
    """
    t0, cpu0 = time.perf_counter(), time.process_time()
    if code_hash() != task.settings.code:
        raise RuntimeError(f"this worker (pid {os.getpid()}) runs other bearing_ros code or "
                           f"library versions (code {code_hash()}, the client's "
                           f"{task.settings.code}): install the same version everywhere")
    signals = simulate_rows(task, together)
    t1 = time.perf_counter()
    table = shard_table(task, signals)
    del signals
    t2 = time.perf_counter()
    path = Path(task.path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if Path(os.path.realpath(path.parent)) != path.parent:
        raise RuntimeError(f"{path.parent} leads elsewhere (a link in its path): not written")
    digest = write_table(table, path)
    return {"shard": task.index, "records": int(task.record_id.size), "pid": os.getpid(),
            "sha256": digest, "simulate_s": t1 - t0, "indicators_s": t2 - t1,
            "write_s": time.perf_counter() - t2, "cpu_s": time.process_time() - cpu0}


def read_identity(path: Path) -> dict[str, Any]:
    """The identity in a shard's (or the manifest's) metadata.

    Raises:
        ShardError: for a file that is missing, not Parquet, or has no identity.
    """
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except FileNotFoundError:
        raise ShardError(f"{path.name}: missing") from None
    except (OSError, ValueError) as exc:
        raise ShardError(f"{path.name}: not a readable Parquet file ({exc})") from None
    if META_KEY not in meta:
        raise ShardError(f"{path.name}: not a bearing_ros dataset file")
    return json.loads(meta[META_KEY])


def verify_shard(path: Path, settings: Settings, record_ids: np.ndarray) -> None:
    """Check that a shard on disk is the planned one, whole: its identity, its record ids, every
    page checksum, and the length of every signal.

    Raises:
        ShardError: one line saying what is wrong.
    """
    import pyarrow.parquet as pq

    identity = read_identity(path)
    want = settings.identity()
    for key, value in want.items():
        if identity.get(key) != value:
            raise ShardError(f"{path.name}: made with {key} {identity.get(key)!r}, this run has "
                             f"{value!r}")
    if identity.get("record_ids") != [int(r) for r in record_ids]:
        raise ShardError(f"{path.name}: holds other records than planned")
    n = int(round(settings.duration_s * settings.fs_hz))
    seen, lengths = [], []
    try:
        handle = pq.ParquetFile(path, page_checksum_verification=True)
        for batch in handle.iter_batches(batch_size=CHECK_BATCH_ROWS):
            seen.extend(batch.column("record_id").to_pylist())
            lengths += [batch.column(name).value_lengths().to_numpy() for name in SIGNAL_COLUMNS]
    except (OSError, ValueError) as exc:
        raise ShardError(f"{path.name}: unreadable ({exc})") from None
    if any(np.any(length != n) for length in lengths):
        raise ShardError(f"{path.name}: a signal is not {n} samples long")
    if seen != identity["record_ids"]:
        raise ShardError(f"{path.name}: record_id column differs from its metadata")

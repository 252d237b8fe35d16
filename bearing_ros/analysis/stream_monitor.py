"""The stream-monitoring core: chunks and stream metadata in, health updates and a status out.

Pure Python/NumPy, no ROS. The monitor node parses messages, queues them and hands them to a
:class:`StreamMonitor` (parse -> queue -> core -> publish); ``bearing-ros analyze`` replays a log
through the same class, so live and offline give the same updates on the same data. It owns:

**The metadata rule.** Stream metadata (:class:`~bearing_ros.io.stream.StreamMeta`) holds from its
``first_sample`` on, for the run of the source it names (``stream_id``): a chunk is analysed with
the latest metadata received whose ``first_sample`` is at or before the chunk's first sample.
Metadata of another run waits until that run starts (its sample clock back at 0). Every
operating fact it states reaches the estimator (:class:`StreamFacts`: sample rate, bearing incl. a
custom geometry, speed, load, sensor noise, spall width and depth). Without metadata (or with
``use_stream_meta`` off) the facts given at construction hold.

**Sample accounting.** Chunks are placed by their first sample. A chunk that leaves a hole is
held back for one chunk, so a swapped pair is put back in order; a hole that stays is counted in
``dropped_samples`` (samples that never came; one that comes later is taken off again and
counted as reordered). A chunk whose samples all came before is a duplicate. Sequence numbers
only name chunks: a jump in them loses nothing. A chunk at sample 0 with sequence 0 (or any chunk
going back in time while metadata of a new run waits) starts a new stream.

**The window's life cycle.** The window starts afresh at a stream start, a restart of the source
(``continuous: false``), a change of the facts, a hole, and after a refused chunk; no window is
judged until a full window of contiguous samples has arrived after it. Windows start on a grid
of hops counted from the run's sample 0, so receivers that joined at different chunks (the live
monitor, a recorder) judge the same windows. A chunk longer than
``max_chunk_s`` is refused (counted, one line), so no chunk costs more than that much analysis.

**The speed channel.** A source that measures the shaft speed sends it beside the samples, one
value per sample (rev/min), in chunks placed by the same first sample (:meth:`StreamMonitor.
speed`); a vibration chunk whose speed has come is analysed with it, so that a window whose
speed varies by more than the line search's tolerance is judged over shaft angle
(:func:`~bearing_ros.analysis.diagnostics.analyze`) and without a clearance. Once a source has
sent a speed, and for the first chunk of a stream (whether the source sends one is not known
yet), a chunk that comes before its speed waits for it until the next chunk (the two topics are
not ordered against each other: a recorder may log them either way round, and the replay must
judge as the live monitor did). A chunk whose speed does not come counts as of
unknown speed, and a window holding one is judged at the nominal speed of the facts. At most
:data:`SPEED_CHUNKS_KEPT` speed chunks wait.

**Health with hysteresis** (:class:`HealthFilter`). The fault call and the clearance each give a
level per window (:func:`~bearing_ros.analysis.estimator.health_level`); the published level is
the higher of two filtered levels. The clearance level moves at once when the estimate's whole
95 % interval lies beyond a class limit; otherwise a level moves only when the last
``hysteresis_updates`` windows all put it on the same side, and then to the level all of them
support. The fault level moves only that way (a fault call has no interval).

**The status** (:meth:`StreamMonitor.status`): the last update's level while updates keep coming;
STALE with the reason when none came when due: no data (no chunk for a chunk's length plus a
hop), machine stopped (rpm 0), constant samples (a dead sensor: no window is judged across
them), the analysis busy
(calibrating a new operating point), a window still filling after a restart, or a stream the
analysis cannot take.
"""

from __future__ import annotations

import inspect
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..io.stream import Chunk, MalformedChunk, StreamMeta
from ..limits import LIMITS
from ..physics.bearing import Bearing
from ..physics.model import Operating
from ..physics.rig import Rig
from .calibration import Baseline, Calibrator
from .diagnostics_config import DiagnosticsConfig
from .estimator import (HEALTH_LEVELS, HealthReport, baseline_clearance, check_baseline_clearance,
                        health_level)
from .monitor import RollingMonitor

_ROLLING = inspect.signature(RollingMonitor).parameters

STATUS_TASK = "bearing health"
"""The status's task name; the full name is ``<node>: bearing health`` as diagnostic_updater
writes it (with ``use_fqn``: the node's fully qualified name, e.g. ``/pair3/monitor``)."""
STALE = "STALE"

COUNTERS: tuple[str, ...] = ("chunks", "updates", "dropped_samples", "reordered_chunks",
                             "duplicate_chunks", "malformed_chunks", "nonfinite_chunks",
                             "oversized_chunks", "malformed_meta", "stream_starts")
"""The counters every status carries: chunks received (well-formed), updates published, samples
that never came, chunks that came late (after a later one), chunks received twice, chunks whose
layout or values are broken, chunks with NaN/inf, chunks refused as longer than
``max_chunk_s``, metadata messages that could not be used, stream starts (a source run begun)."""


SPEED_CHUNKS_KEPT = 64
"""Speed chunks kept waiting for their vibration chunks (the oldest go first)."""


def status_name(node_name: str) -> str:
    """The status name of a monitor node (its fully qualified name, e.g. ``/monitor``)."""
    return f"{node_name}: {STATUS_TASK}"


@dataclass(frozen=True)
class StreamFacts:
    """The operating facts a stream states (or the user gives), as the estimator takes them.

    Attributes:
        fs_hz: sample rate, Hz.
        bearing: the geometry.
        rpm: nominal shaft speed, rev/min (0: the machine stands).
        load_n: radial load, N.
        noise_rms: sensor noise, RMS m/s^2 (simulated into the calibration).
        defect_width_mm, defect_depth_mm: the spall size the fault curves assume, mm.
        source: where the facts come from (``metadata``, ``parameters``, ``options``); not
            compared.
    """

    fs_hz: float
    bearing: Bearing
    rpm: float
    load_n: float = Operating.load_n
    noise_rms: float = 0.0
    defect_width_mm: float = Operating.defect_width_mm
    defect_depth_mm: float = Operating.defect_depth_mm
    source: str = field(default="parameters", compare=False)

    @classmethod
    def from_meta(cls, meta: StreamMeta) -> "StreamFacts":
        """The facts of stream metadata.

        Raises:
            ValueError: for a geometry or operating values that do not make a bearing.
        """
        op = meta.operating_point()
        if not (math.isfinite(meta.noise_rms) and meta.noise_rms >= 0):
            raise ValueError(f"noise_rms must be a non-negative number, got {meta.noise_rms}")
        return cls(float(meta.fs_hz), meta.bearing_model(), op.rpm, op.load_n,
                   float(meta.noise_rms), op.defect_width_mm, op.defect_depth_mm, "metadata")

    def describe(self) -> str:
        return (f"bearing {self.bearing.name}, {self.rpm:g} rpm, {self.load_n:g} N, fs "
                f"{self.fs_hz:g} Hz, noise {self.noise_rms:g} m/s^2, spall "
                f"{self.defect_width_mm:g} x {self.defect_depth_mm:g} mm")

    def changes_from(self, old: "StreamFacts") -> str:
        """The fields that differ from ``old``, e.g. ``rpm 1500 -> 1800``."""
        diffs = []
        for name in ("fs_hz", "rpm", "load_n", "noise_rms", "defect_width_mm",
                     "defect_depth_mm"):
            if getattr(self, name) != getattr(old, name):
                diffs.append(f"{name} {getattr(old, name):g} -> {getattr(self, name):g}")
        if self.bearing != old.bearing:
            diffs.append(f"bearing {old.bearing.name} -> {self.bearing.name}")
        return ", ".join(diffs)


@dataclass(frozen=True)
class MonitorSettings:
    """How the stream is monitored (the node's parameters, ``analyze``'s options).

    Attributes:
        window_s, hop_s: analysis window and update interval, s.
        channel: analysed axis (0 X, 1 Y).
        max_chunk_s: longest chunk accepted, s of data; a longer one is refused.
        hysteresis_updates: windows that must agree before a level moves without the interval's
            say (1: no hysteresis). With the default window and hop, the first and the fifth
            window share no sample.
        use_model: False for the fault lines alone (no calibration, no clearance).
        config: analysis settings.
        rig: the rig assumed (:mod:`bearing_ros.physics.rig`): its structure makes the curves,
            its sensor gain divides the samples.
    """

    window_s: float = _ROLLING["window_s"].default
    hop_s: float = _ROLLING["hop_s"].default
    channel: int = 1
    max_chunk_s: float = 4.0
    hysteresis_updates: int = 5
    use_model: bool = True
    config: DiagnosticsConfig = DiagnosticsConfig()
    rig: Rig = Rig()

    def __post_init__(self) -> None:
        for name in ("window_s", "hop_s", "max_chunk_s", "hysteresis_updates"):
            LIMITS[name].check(name, getattr(self, name))


# --- health with hysteresis -----------------------------------------------------------------------

class _Level:
    """One filtered level (an index into HEALTH_LEVELS) and the raw levels of recent windows."""

    def __init__(self, updates: int) -> None:
        self.level = 0
        self.recent: deque[int] = deque(maxlen=updates)

    def step(self, raw: int | None, sure_low: int = 0, sure_high: int = 2) -> None:
        """One window's raw level (None: no say) and the bounds it is certain of."""
        if raw is None:
            self.recent.clear()
            return
        self.recent.append(raw)
        if sure_low > self.level:
            self.level = sure_low
        elif sure_high < self.level:
            self.level = sure_high
        elif len(self.recent) == self.recent.maxlen:
            if min(self.recent) > self.level:
                self.level = min(self.recent)
            elif max(self.recent) < self.level:
                self.level = max(self.recent)

    def pending(self) -> int:
        """How many of the latest windows in a row put the level elsewhere."""
        count = 0
        for raw in reversed(self.recent):
            if raw == self.level:
                break
            count += 1
        return count


class HealthFilter:
    """OK / WARN / ERROR with hysteresis (the rule: see the module docstring)."""

    def __init__(self, updates: int) -> None:
        self.updates = updates
        self.reset()

    def reset(self) -> None:
        self._fault = _Level(self.updates)
        self._clearance = _Level(self.updates)

    def __call__(self, report: HealthReport, bearing: Bearing) -> tuple[str, str]:
        """The filtered level of a window's report and a note when it differs from the window's
        own level (``""`` otherwise)."""
        fault_level, _ = health_level(report.fault, report.fault_confidence, math.nan, bearing)
        self._fault.step(HEALTH_LEVELS.index(fault_level))
        if math.isfinite(report.clearance_um):
            def rank(c: float) -> int:
                return HEALTH_LEVELS.index(health_level("none", 0.0, c, bearing)[0])

            self._clearance.step(rank(report.clearance_um), rank(report.clearance_um_low),
                                 rank(report.clearance_um_high))
        else:
            self._clearance.step(None)
        level = HEALTH_LEVELS[max(self._fault.level, self._clearance.level)]
        if level == report.health:
            return level, ""
        waiting = max(self._fault.pending(), self._clearance.pending())
        return level, (f"{level} held: the window says {report.health} ({waiting} of "
                       f"{self.updates} windows in a row)")


# --- updates and statuses -------------------------------------------------------------------------

def _text(value: float | int) -> str:
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if math.isfinite(value) else "nan"


@dataclass(frozen=True)
class Update:
    """One judged window.

    Attributes:
        report: the estimator's report of the window (its ``health`` is the window's own).
        level: the published level after hysteresis (OK / WARN / ERROR).
        note: why ``level`` differs from the window's own (``""`` when it does not).
        message: one line for a status message.
        start_sample, end_sample: the window, stream sample indices (end exclusive).
        sequence: sequence number of the chunk that completed the window.
        stamp_ns: the stamp that chunk was handed in with (e.g. its publication time).
        facts: the operating facts the window was judged with.
        counters: the counters when the window was judged.
        baseline: the baseline the window was judged against, one line (``""``: none).
    """

    report: HealthReport
    level: str
    note: str
    message: str
    start_sample: int
    end_sample: int
    sequence: int
    stamp_ns: int
    facts: StreamFacts
    counters: dict[str, int]
    baseline: str = ""

    def text_values(self) -> dict[str, str]:
        return {"fault": self.report.fault, "iso_class": self.report.iso_class,
                "health": self.level,
                "health_window": self.report.health, "line_fault": self.report.line_fault,
                "bearing": self.facts.bearing.name, "baseline": self.baseline}

    def numeric_values(self) -> dict[str, float]:
        r, f = self.report, self.facts
        out = {"fault_confidence": r.fault_confidence, "clearance_um": r.clearance_um,
               "clearance_um_low": r.clearance_um_low, "clearance_um_high": r.clearance_um_high,
               "model_fit": r.model_fit, "spall_width_mm": r.spall_width_mm,
               "spall_width_mm_low": r.spall_width_mm_low,
               "spall_width_mm_high": r.spall_width_mm_high}
        out.update(r.features)
        out.update({"start_sample": float(self.start_sample), "end_sample": float(self.end_sample),
                    "sequence": float(self.sequence), "fs_hz": f.fs_hz, "rpm": f.rpm,
                    "load_n": f.load_n, "noise_rms": f.noise_rms,
                    "defect_width_mm": f.defect_width_mm, "defect_depth_mm": f.defect_depth_mm})
        out.update({k: float(v) for k, v in self.counters.items()})
        return out

    def values(self) -> dict[str, str]:
        """Everything the status carries, as text (numbers exactly: ``repr``)."""
        out = self.text_values()
        out.update({k: _text(v) for k, v in self.numeric_values().items()})
        return out


@dataclass(frozen=True)
class Status:
    """What the monitor says now.

    Attributes:
        level: OK / WARN / ERROR from the last update, or STALE.
        message: one line.
        values: key/value pairs (text).
        key: what kind of status it is (the level and, when STALE, the reason's kind): a
            publisher sends a status at once when the key changes.
        update: the update a status of that level repeats (None when STALE): a publisher
            that publishes every update itself sends no repeat of one it has not published yet.
    """

    level: str
    message: str
    values: dict[str, str]
    key: tuple[str, str]
    update: Update | None = None


@dataclass
class _Pending:
    first_sample: int
    stream_id: str
    continuous: bool
    facts: StreamFacts


# --- the core -------------------------------------------------------------------------------------

class StreamMonitor:
    """The monitor's core (see the module docstring).

    Args:
        settings: window, hop, channel, chunk limit, hysteresis.
        calibrator: where the curves come from (default: a memory-only one of its own).
        fallback: the facts used without metadata (None: chunks wait for metadata).
        use_stream_meta: False to ignore stream metadata (a real sensor described by
            ``fallback``).
        clock: monotonic seconds, for the status's staleness.

    :meth:`meta`, :meth:`chunk`, :meth:`reject` and :meth:`flush` are called from one thread;
    :meth:`arrived` and :meth:`status` may be called from another (they only read and write
    single references).
    """

    def __init__(self, settings: MonitorSettings = MonitorSettings(),
                 calibrator: Calibrator | None = None, *, fallback: StreamFacts | None = None,
                 use_stream_meta: bool = True,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.settings = settings
        self.calibrator = Calibrator() if calibrator is None else calibrator
        self._fallback = fallback
        self._use_meta = use_stream_meta
        self._clock = clock
        self.counters = dict.fromkeys(COUNTERS, 0)
        self.notices: list[str] = []
        """One line per kind of trouble, the first time it happens (the caller logs them)."""
        self.changes: list[str] = []
        """One line per change asked for and made (a baseline set), for the caller to log as
        information and clear."""
        self._noted: set[str] = set()
        self._filter = HealthFilter(settings.hysteresis_updates)
        self._pending: list[_Pending] = []
        self._stream_id: str | None = None
        self._facts: StreamFacts | None = None
        self._monitor: RollingMonitor | None = None
        self._next: int | None = None       # stream index of the next new sample
        self._held: tuple[Chunk, int] | None = None
        self._holes: deque[list[int]] = deque(maxlen=64)  # [start, end) never received (yet)
        # the state status() reads (single references, written here only)
        self._problem: tuple[str, str] | None = None  # (kind, reason) why windows are not judged
        self._window_start = 0
        self._reset_reason = "the start of the stream"
        self._constant_since: int | None = None
        self._busy_since: float | None = None
        self._arrived_s: float | None = None
        self._chunk_s = 0.0
        self._last: Update | None = None
        self._last_s: float | None = None
        self._speeds: dict[int, np.ndarray] = {}  # first sample -> shaft speed, rev/min
        self._waiting: tuple[Chunk, int] | None = None  # a chunk whose speed has not come yet
        self._speeds_sent = False  # the source sends a speed channel
        self._baseline: Baseline | None = None  # carried to the next RollingMonitor
        self._mark: tuple[float, float, str] | None = None  # a mark made before one existed

    @property
    def facts(self) -> StreamFacts | None:
        """The facts in force (the fallback until metadata arrives)."""
        return self._facts or self._fallback

    # --- the baseline ----------------------------------------------------------------------------

    def mark_baseline(self, clearance_um: float, clearance_sd_um: float = 0.0,
                      source: str = "") -> None:
        """Take the next judged window as the baseline
        (:meth:`~bearing_ros.analysis.monitor.RollingMonitor.mark_baseline`); what came of it
        is a change (set) or a notice (refused), and a reason of that window's report.

        Raises:
            ValueError: for a clearance that is not a finite non-negative number.
        """
        check_baseline_clearance(clearance_um, clearance_sd_um)
        self._mark = (float(clearance_um), float(clearance_sd_um), source)
        if self._monitor is not None:
            self._monitor.mark_baseline(*self._mark)
            self._mark = None

    def set_baseline(self, text: str) -> None:
        """The baseline as a person gives it (:func:`~bearing_ros.analysis.estimator.
        baseline_clearance`: a clearance in um or an ISO class of the stream's bearing, the
        next window marked; ``""``: none from now on).

        Raises:
            ValueError: for a value that is neither, or without a bearing yet for a class.
        """
        facts = self.facts
        given = baseline_clearance(text, facts.bearing if facts else None)
        if given is None:
            self.drop_baseline()
        else:
            self.mark_baseline(*given)

    def drop_baseline(self) -> None:
        """Estimate without a baseline from now on (and drop a pending mark)."""
        self.baseline = self._mark = None
        if self._monitor is not None:
            self._monitor.drop_baseline()

    @property
    def baseline(self) -> Baseline | None:
        """The baseline in force (settable, e.g. to one fitted on a record)."""
        return self._monitor.baseline if self._monitor is not None else self._baseline

    @baseline.setter
    def baseline(self, value: Baseline | None) -> None:
        self._baseline = value
        if self._monitor is not None:
            self._monitor.baseline = value

    # --- input -----------------------------------------------------------------------------------

    def meta(self, meta: StreamMeta | str) -> None:
        """Take stream metadata (parsed, or its JSON text). Unusable metadata is counted in
        ``malformed_meta``, noted once and ignored."""
        if not self._use_meta:
            return
        try:
            if isinstance(meta, str):
                meta = StreamMeta.from_json(meta)
            facts = StreamFacts.from_meta(meta)
        except ValueError as exc:
            self._count("malformed_meta", "malformed_meta",
                        f"skipping unusable stream metadata ({exc})")
            return
        # keep the current run's metadata and the newest other run's, nothing older
        newest_other = meta.stream_id if meta.stream_id != self._stream_id else None
        self._pending = [p for p in self._pending
                         if p.stream_id in (self._stream_id, newest_other, meta.stream_id)]
        self._pending.append(_Pending(int(meta.first_sample), meta.stream_id,
                                      bool(meta.continuous), facts))

    def speed(self, first_sample: int, speed_rpm: np.ndarray) -> list[Update]:
        """Take the shaft speed of the samples from ``first_sample`` on, rev/min (one value per
        sample of the vibration chunk with that first sample); the updates of the chunk that
        waited for it, if one did. A speed that is not finite and non-negative is counted as a
        malformed chunk, noted once and ignored."""
        rpm = np.asarray(speed_rpm, dtype=float).ravel()
        if rpm.size == 0 or not np.all(np.isfinite(rpm)) or rpm.min() < 0:
            self._count("malformed_chunks", "malformed:speed",
                        f"skipping a speed chunk at sample {first_sample} that is empty, not "
                        "finite or negative")
            return []
        self._speeds[int(first_sample)] = rpm
        self._speeds_sent = True
        while len(self._speeds) > SPEED_CHUNKS_KEPT:
            del self._speeds[min(self._speeds)]
        if self._waiting is None or self._waiting[0].first_sample != first_sample:
            return []
        self._busy_since = self._clock()
        try:
            return self._release()
        finally:
            self._busy_since = None

    def _release(self) -> list[Update]:
        """The chunk that waits for its speed goes on (with it, or without when it did not
        come)."""
        waiting, self._waiting = self._waiting, None
        return [] if waiting is None else self._place(*waiting)

    def _speed_of(self, c: Chunk) -> np.ndarray | None:
        """The shaft speed of a chunk's samples, rev/s, when it came (dropping older ones)."""
        for first in [f for f in self._speeds if f < c.first_sample]:
            del self._speeds[first]
        rpm = self._speeds.pop(c.first_sample, None)
        return None if rpm is None or rpm.size != c.n else rpm / 60.0

    def reject(self, error: MalformedChunk) -> None:
        """Count a message that did not parse as a chunk (:func:`~bearing_ros.io.stream.
        parse_chunk`'s error)."""
        counter = "nonfinite_chunks" if error.kind == "nonfinite" else "malformed_chunks"
        seq = "unknown" if error.sequence is None else error.sequence
        self._count(counter, f"malformed:{error.kind}",
                    f"skipping malformed chunk seq={seq} ({error.kind}: {error})")

    def arrived(self) -> None:
        """A chunk arrived (call on receipt, before queueing: the status's data clock)."""
        self._arrived_s = self._clock()

    def chunk(self, chunk: Chunk, stamp_ns: int = 0) -> list[Update]:
        """Take one well-formed chunk; the updates of every window it completes (in order)."""
        self._busy_since = now = self._clock()
        self._arrived_s = now if self._arrived_s is None else max(self._arrived_s, now)
        self.counters["chunks"] += 1
        try:
            if self._refused(chunk):
                return []
            out = self._release()  # one that waited for its speed goes on without it
            if (self._speeds_sent or self._next is None) and \
                    chunk.first_sample not in self._speeds:
                self._waiting = (chunk, stamp_ns)  # its speed may come just after it
                return out
            return out + self._place(chunk, stamp_ns)
        finally:
            self._busy_since = None

    def flush(self) -> list[Update]:
        """The end of the input: a chunk waiting for its speed, and one held back behind a
        hole, are analysed now."""
        out = self._release()
        held, self._held = self._held, None
        return out + ([] if held is None else
                      self._accept(*held, hole=held[0].first_sample - self._next))

    # --- placing chunks ---------------------------------------------------------------------------

    def _place(self, c: Chunk, stamp_ns: int) -> list[Update]:
        out: list[Update] = []
        expected = self._next
        if expected is None or (c.first_sample < expected and self._starts_a_run(c)):
            out += self.flush()
            self._start_stream()
            return out + self._accept(c, stamp_ns, new_stream=True)
        if c.first_sample == expected:
            out += self._accept(c, stamp_ns)
            if self._held is not None:  # c came after the held one, its successor
                later, later_stamp = self._held
                self._count("reordered_chunks", "reordered",
                            f"chunk seq={c.sequence} arrived after seq={later.sequence}; put "
                            "back in order")
                if later.first_sample <= self._next:
                    self._held = None
                    out += self._place(later, later_stamp)
            return out
        if c.first_sample > expected:
            if self._held is None:
                self._held = (c, stamp_ns)
                return out
            if self._held[0].first_sample == c.first_sample:
                self._late(c)
                return out
            # a second chunk past the hole: the hole is real
            first, second = sorted([self._held, (c, stamp_ns)], key=lambda h: h[0].first_sample)
            self._held = None
            out += self._accept(*first, hole=first[0].first_sample - expected)
            return out + self._place(*second)
        self._late(c)
        return out

    def _starts_a_run(self, c: Chunk) -> bool:
        """Whether a chunk going back in time starts a new run of the source (rather than
        being late): back at sample 0 with sequence 0, metadata of another run waiting, or more
        than a window back without filling a hole."""
        if (c.sequence == 0 and c.first_sample == 0) or any(
                p.stream_id != self._stream_id for p in self._pending):
            return True
        facts = self.facts
        horizon = int(self.settings.window_s * facts.fs_hz) if facts else 0
        end = c.first_sample + c.n
        return end <= self._next - horizon and not any(
            min(end, b) > max(c.first_sample, a) for a, b in self._holes)

    def _refused(self, c: Chunk) -> bool:
        """Refuse a chunk longer than ``max_chunk_s`` (at the sample rate in force) before it
        costs anything; the stream runs on past it when it was the next one."""
        facts = self.facts
        if facts is None or c.n <= self.settings.max_chunk_s * facts.fs_hz:
            return False
        self._count("oversized_chunks", "oversized",
                    f"refused chunk seq={c.sequence}: {c.n} samples per axis "
                    f"({c.n / facts.fs_hz:.3g} s), more than max_chunk_s = "
                    f"{self.settings.max_chunk_s:g} s")
        if c.first_sample == self._next:
            self._next += c.n
            self._restart_window(f"the refused chunk seq={c.sequence}", self._next)
        return True

    def _late(self, c: Chunk) -> None:
        """A chunk whose samples lie before the next expected one: late, or a duplicate."""
        start, end = c.first_sample, c.first_sample + c.n
        recovered = 0
        for hole in list(self._holes):
            a, b = hole
            overlap = min(end, b) - max(start, a)
            if overlap > 0:
                recovered += overlap
                self._holes.remove(hole)
                self._holes.extend(h for h in ([a, start], [end, b]) if h[1] > h[0])
        if recovered:
            self.counters["dropped_samples"] -= recovered
            self._count("reordered_chunks", "reordered",
                        f"chunk seq={c.sequence} came after its successors (too late for the "
                        "window); its samples are not counted as dropped")
        else:
            self._count("duplicate_chunks", "duplicate",
                        f"chunk seq={c.sequence} (first sample {c.first_sample}) received "
                        "again; skipped")

    def _start_stream(self) -> None:
        self.counters["stream_starts"] += 1
        others = [p for p in self._pending if p.stream_id != self._stream_id]
        self._pending = others
        self._stream_id = others[-1].stream_id if others else None
        self._next = None
        self._holes.clear()

    # --- analysing chunks in order ----------------------------------------------------------------

    def _in_force(self, c: Chunk) -> tuple[StreamFacts | None, bool]:
        """The facts for a chunk by the metadata rule, and whether the source restarted."""
        applicable = [p for p in self._pending if p.first_sample <= c.first_sample
                      and (self._stream_id is None or p.stream_id == self._stream_id)]
        if not applicable:
            return (self._facts or self._fallback), True
        self._pending = [p for p in self._pending if p not in applicable]
        self._stream_id = applicable[-1].stream_id
        continuous = all(p.continuous or p.first_sample == 0 for p in applicable)
        return applicable[-1].facts, continuous

    def _accept(self, c: Chunk, stamp_ns: int, hole: int = 0,
                new_stream: bool = False) -> list[Update]:
        facts, continuous = self._in_force(c)
        self._next = c.first_sample + c.n
        if hole:
            self.counters["dropped_samples"] += hole
            self._holes.append([c.first_sample - hole, c.first_sample])
            self._count(None, "dropped",
                        f"{hole} samples missing before chunk seq={c.sequence} (first sample "
                        f"{c.first_sample}); counted in dropped_samples")
        if facts is None:
            self._problem = ("metadata", "waiting for stream metadata (sample rate, bearing, "
                                         "speed)")
            return []
        reason = None
        if facts != self._facts:
            reason = ("the start of the analysis" if self._facts is None else
                      f"a change at sample {c.first_sample}: {facts.changes_from(self._facts)}")
            self._configure(facts)
        elif not continuous:
            reason = f"a restart of the source at sample {c.first_sample}"
        elif hole:
            reason = f"{hole} missing samples before chunk seq={c.sequence}"
        elif new_stream:
            reason = "a new stream"
        if reason:
            self._restart_window(reason, c.first_sample)
        self._chunk_s = c.n / facts.fs_hz
        if self._monitor is None:
            return []
        x = c.samples[self.settings.channel] / self.settings.rig.sensor_gain
        if c.n > 1 and x.min() == x.max():  # a dead sensor: no window is judged across it
            if self._constant_since is None:
                self._constant_since = c.first_sample
            self._restart_window(f"constant samples from sample {self._constant_since}",
                                 self._next)
            self._problem = ("constant", f"the signal is constant from sample "
                                         f"{self._constant_since} on (dead sensor?)")
            return []
        if self._constant_since is not None:  # alive again
            self._constant_since = self._problem = None
        skip = min(c.n, max(0, self._window_start - c.first_sample))  # up to the hop grid
        speed = self._speed_of(c)
        reports = self._monitor.push(x[skip:], first_sample=c.first_sample + skip,
                                     shaft_hz=None if speed is None else speed[skip:])
        self.notices += self._monitor.refused
        self.changes += self._monitor.news
        self._monitor.refused.clear()
        self._monitor.news.clear()
        out = []
        for report in reports:
            self._problem = None
            out.append(self._judge(report, c, stamp_ns, facts))
        return out

    def _configure(self, facts: StreamFacts) -> None:
        if self._facts is None or facts.bearing != self._facts.bearing:
            self._filter.reset()  # another machine: its history does not carry over
        self._facts = facts
        if self._monitor is not None:  # the same rig: its baseline (and a mark) carry over
            self._baseline = self._monitor.baseline
            self._mark = self._monitor.marked or self._mark
        self._monitor = None
        self._problem = None
        s = self.settings
        if facts.rpm == 0:
            self._problem = ("stopped", "machine stopped (rpm 0 in the stream metadata)")
            return
        try:
            self._monitor = RollingMonitor(
                facts.fs_hz, facts.bearing, facts.rpm, facts.load_n, s.window_s, s.hop_s,
                channel=s.channel, noise_rms=facts.noise_rms,
                defect_width_mm=facts.defect_width_mm, defect_depth_mm=facts.defect_depth_mm,
                config=s.config, calibrator=self.calibrator, use_model=s.use_model,
                structure=s.rig.structure)
        except ValueError as exc:
            self._problem = ("cannot", f"cannot analyse {facts.describe()}: {exc}")
            return
        self._monitor.baseline = self._baseline
        if self._mark is not None:
            self._monitor.mark_baseline(*self._mark)
            self._mark = None

    def _restart_window(self, reason: str, start: int) -> None:
        """The next window starts at the first hop boundary (counted from sample 0) at or after
        ``start``: receivers that joined at different chunks judge the same windows."""
        if self._monitor is not None:
            self._monitor.analyzer.reset()
            hop = self._monitor.analyzer.hop_samples
            start = -(-start // hop) * hop
        self._window_start = start
        self._reset_reason = reason

    def _judge(self, report: HealthReport, c: Chunk, stamp_ns: int,
               facts: StreamFacts) -> Update:
        self.counters["updates"] += 1
        level, note = self._filter(report, facts.bearing)
        window = self._monitor.analyzer.window_samples
        baseline = self._monitor.baseline
        update = Update(report, level, note, _summary(level, report, note),
                        report.end_sample - window, report.end_sample, c.sequence, stamp_ns,
                        facts, dict(self.counters), baseline.describe() if baseline else "")
        self._last, self._last_s = update, self._clock()
        return update

    def _count(self, counter: str | None, kind: str, line: str) -> None:
        if counter is not None:
            self.counters[counter] += 1
        if kind not in self._noted:
            self._noted.add(kind)
            self.notices.append(line + "; further ones are only counted")

    # --- the status -------------------------------------------------------------------------------

    def status(self) -> Status:
        """What the monitor says now (see the module docstring); safe from another thread."""
        now = self._clock()
        hop = self.settings.hop_s
        last, last_s, arrived = self._last, self._last_s, self._arrived_s
        counters = {k: str(v) for k, v in self.counters.items()}
        due = max(2 * hop, self._chunk_s + hop)
        silent = arrived is None or now - arrived > self._chunk_s + hop
        if last is not None and not silent and now - last_s <= due:
            values = dict(last.values())
            values.update(counters)
            return Status(last.level, last.message, values, (last.level, ""), last)
        # an overdue update with no chunk for one and a half chunks: the data stopped
        silent = silent or now - arrived > 1.5 * self._chunk_s
        kind, reason = self._stale_reason(now, arrived, silent)
        values = {"stale_reason": kind, **counters}
        if last is not None:
            values["last_end_sample"] = str(last.end_sample)
        return Status(STALE, reason, values, (STALE, kind))

    def _stale_reason(self, now: float, arrived: float | None, silent: bool) -> tuple[str, str]:
        if arrived is None:
            return "waiting", "waiting for vibration data"
        if silent:
            return "silent", f"no vibration data for {now - arrived:.1f} s"
        busy = self._busy_since
        if busy is not None and now - busy > self.settings.hop_s:
            return "busy", (f"analysing: busy for {now - busy:.1f} s (a new operating point is "
                            "calibrated first)")
        problem = self._problem
        if problem is not None:
            return problem
        facts, start = self._facts, self._window_start
        if facts is not None and self._next is not None:
            have = max(0, self._next - start) / facts.fs_hz
            if have < self.settings.window_s:
                return "filling", (f"filling the window after {self._reset_reason}: "
                                   f"{have:.2f} of {self.settings.window_s:g} s")
        last_s = self._last_s
        late = now - (last_s if last_s is not None else arrived)
        return "behind", f"no update for {late:.1f} s (the analysis is behind the stream)"


def _summary(level: str, report: HealthReport, note: str) -> str:
    """One line: the level, the fault, the clearance, the reasons."""
    clearance = ("no clearance" if not math.isfinite(report.clearance_um)
                 else f"clearance {report.clearance_um:.1f} um "
                      f"[{report.clearance_um_low:.1f}, {report.clearance_um_high:.1f}] "
                      f"{report.iso_class}")
    reasons = ([note] if note else []) + list(report.reasons)
    return (f"{level}: fault {report.fault} ({report.fault_confidence:.2f}), {clearance}"
            + (f"; {'; '.join(reasons)}" if reasons else ""))

"""The stream-monitoring core: chunks and stream metadata in, health updates and a status out.

Pure Python/NumPy, no ROS. The monitor node parses messages, queues them and hands them to a
:class:`StreamMonitor` (parse -> queue -> core -> publish); ``bearing-ros analyze`` replays a log
through the same class, so live and offline give the same updates on the same data. It owns:

**The metadata rule** (:class:`~bearing_ros.analysis.stream_facts.MetadataRule`): a chunk is
analysed with the latest metadata of its run that holds from its first sample on; without
metadata (or with ``use_stream_meta`` off), with the facts given at construction.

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
monitor, a recorder) judge the same windows. A chunk longer than ``max_chunk_s`` is refused
(counted, one line), so no chunk costs more than that much analysis.

**The speed channel** (:mod:`~bearing_ros.analysis.speed_channel`): a chunk is analysed with the
shaft speed sent beside it, when it came; a chunk may wait for its speed until the next chunk.

**Health with hysteresis** (:mod:`~bearing_ros.analysis.health`): the published level moves only
when the last windows agree, or the clearance's interval is sure of it.

**The status** (:meth:`StreamMonitor.status`): the last update's level while updates keep
coming; STALE with the reason when none came when due: no data (no chunk for a chunk's length
plus a hop), machine stopped (rpm 0), constant samples (a dead sensor: no window is judged across
them), calibrating a new operating point (with its progress: the calibrator's
:class:`~bearing_ros.analysis.calibration.CalibrationProgress`, curve and run, in the message
and in ``calibration_*`` values), the analysis otherwise busy, a window still filling after a
restart, or a stream the analysis cannot take.

**Events are returned** (:class:`~bearing_ros.analysis.status.Events`). Every call that takes
input (:meth:`StreamMonitor.meta`, :meth:`~StreamMonitor.reject`, :meth:`~StreamMonitor.chunk`,
:meth:`~StreamMonitor.speed`, :meth:`~StreamMonitor.flush`) returns the events of that call: the
updates of the windows it judged, the notices (trouble: the first of each kind, which is then only
counted, and every baseline refused; the caller logs a warning) and the changes (a baseline set:
the caller logs information). Nothing waits in the core for the caller to read and clear; what
it keeps is state: the ``counters`` and the kinds of trouble already noted. A baseline asked for
(:meth:`StreamMonitor.set_baseline`) is taken with the next judged window: the call that judges
it says what came of it.
"""

from __future__ import annotations

import time
from collections import deque
from typing import Callable

import numpy as np

from ..io.stream import Chunk, MalformedChunk, StreamMeta
from .calibration import Baseline, Calibrator
from .estimator import HealthReport, baseline_clearance, check_baseline_clearance
from .health import HealthFilter
from .monitor import RollingMonitor
from .speed_channel import SpeedChannel
from .status import COUNTERS, STALE, Events, Status, Update, summary
from .stream_facts import MetadataRule, MonitorSettings, StreamFacts


class StreamMonitor:
    """The monitor's core (see the module docstring).

    Args:
        settings: window, hop, channel, chunk limit, hysteresis.
        calibrator: where the curves come from (default: a memory-only one of its own).
        fallback: the facts used without metadata (None: chunks wait for metadata).
        use_stream_meta: False to ignore stream metadata (a real sensor described by
            ``fallback``).
        clock: monotonic seconds, for the status's staleness.

    :meth:`meta`, :meth:`chunk`, :meth:`speed`, :meth:`reject`, :meth:`flush` and the baseline's
    setters are called from one thread; :meth:`arrived` and :meth:`status` may be called from
    another (they only read and write single references).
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
        self._noted: set[str] = set()  # the kinds of trouble noticed once already
        self._filter = HealthFilter(settings.hysteresis_updates)
        self._rule = MetadataRule()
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
        self._speeds = SpeedChannel()
        self._waiting: tuple[Chunk, int] | None = None  # a chunk whose speed has not come yet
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
        is a change (set) or a notice (refused) of the call that judges that window, and a
        reason of its report.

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

    def meta(self, meta: StreamMeta | str) -> Events:
        """Take stream metadata (parsed, or its JSON text). Unusable metadata is counted in
        ``malformed_meta``, noted once and ignored."""
        out = Events()
        if not self._use_meta:
            return out
        try:
            if isinstance(meta, str):
                meta = StreamMeta.from_json(meta)
            facts = StreamFacts.from_meta(meta)
        except ValueError as exc:
            self._count("malformed_meta", "malformed_meta",
                        f"skipping unusable stream metadata ({exc})", out)
            return out
        self._rule.add(meta, facts)
        return out

    def speed(self, first_sample: int, speed_rpm: np.ndarray) -> Events:
        """Take the shaft speed of the samples from ``first_sample`` on, rev/min (one value per
        sample of the vibration chunk with that first sample); the events of the chunk that
        waited for it, if one did. A speed that is not finite and non-negative is counted as a
        malformed chunk, noted once and ignored."""
        out = Events()
        try:
            self._speeds.add(first_sample, speed_rpm)
        except ValueError as exc:
            self._count("malformed_chunks", "malformed:speed", str(exc), out)
            return out
        if self._waiting is not None and self._waiting[0].first_sample == first_sample:
            self._busy_since = self._clock()
            try:
                self._release(out)
            finally:
                self._busy_since = None
        return out

    def _release(self, out: Events) -> None:
        """The chunk that waits for its speed goes on (with it, or without when it did not
        come)."""
        waiting, self._waiting = self._waiting, None
        if waiting is not None:
            self._place(*waiting, out)

    def reject(self, error: MalformedChunk) -> Events:
        """Count a message that did not parse as a chunk (:func:`~bearing_ros.io.stream.
        parse_chunk`'s error)."""
        out = Events()
        counter = "nonfinite_chunks" if error.kind == "nonfinite" else "malformed_chunks"
        seq = "unknown" if error.sequence is None else error.sequence
        self._count(counter, f"malformed:{error.kind}",
                    f"skipping malformed chunk seq={seq} ({error.kind}: {error})", out)
        return out

    def arrived(self) -> None:
        """A chunk arrived (call on receipt, before queueing: the status's data clock)."""
        self._arrived_s = self._clock()

    def chunk(self, chunk: Chunk, stamp_ns: int = 0) -> Events:
        """Take one well-formed chunk; its events (the updates of every window it completes, in
        order)."""
        out = Events()
        self._busy_since = now = self._clock()
        self._arrived_s = now if self._arrived_s is None else max(self._arrived_s, now)
        self.counters["chunks"] += 1
        try:
            if not self._refused(chunk, out):
                self._release(out)  # one that waited for its speed goes on without it
                if self._speeds.awaited(chunk.first_sample, stream_start=self._next is None):
                    self._waiting = (chunk, stamp_ns)  # its speed may come just after it
                else:
                    self._place(chunk, stamp_ns, out)
        finally:
            self._busy_since = None
        return out

    def flush(self) -> Events:
        """The end of the input: a chunk waiting for its speed, and one held back behind a
        hole, are analysed now; their events."""
        out = Events()
        self._flush(out)
        return out

    def _flush(self, out: Events) -> None:
        self._release(out)
        held, self._held = self._held, None
        if held is not None:
            self._accept(*held, out, hole=held[0].first_sample - self._next)

    # --- placing chunks ---------------------------------------------------------------------------

    def _place(self, c: Chunk, stamp_ns: int, out: Events) -> None:
        expected = self._next
        if expected is None or (c.first_sample < expected and self._starts_a_run(c)):
            self._flush(out)
            self._start_stream()
            self._accept(c, stamp_ns, out, new_stream=True)
        elif c.first_sample == expected:
            self._accept(c, stamp_ns, out)
            if self._held is not None:  # c came after the held one, its successor
                later, later_stamp = self._held
                self._count("reordered_chunks", "reordered",
                            f"chunk seq={c.sequence} arrived after seq={later.sequence}; put "
                            "back in order", out)
                if later.first_sample <= self._next:
                    self._held = None
                    self._place(later, later_stamp, out)
        elif c.first_sample < expected:
            self._late(c, out)
        elif self._held is None:
            self._held = (c, stamp_ns)
        elif self._held[0].first_sample == c.first_sample:
            self._late(c, out)
        else:  # a second chunk past the hole: the hole is real
            first, second = sorted([self._held, (c, stamp_ns)], key=lambda h: h[0].first_sample)
            self._held = None
            self._accept(*first, out, hole=first[0].first_sample - expected)
            self._place(*second, out)

    def _starts_a_run(self, c: Chunk) -> bool:
        """Whether a chunk going back in time starts a new run of the source (rather than
        being late): back at sample 0 with sequence 0, metadata of another run waiting, or more
        than a window back without filling a hole."""
        if (c.sequence == 0 and c.first_sample == 0) or self._rule.other_run_waits():
            return True
        facts = self.facts
        horizon = int(self.settings.window_s * facts.fs_hz) if facts else 0
        end = c.first_sample + c.n
        return end <= self._next - horizon and not any(
            min(end, b) > max(c.first_sample, a) for a, b in self._holes)

    def _refused(self, c: Chunk, out: Events) -> bool:
        """Refuse a chunk longer than ``max_chunk_s`` (at the sample rate in force) before it
        costs anything; the stream runs on past it when it was the next one."""
        facts = self.facts
        if facts is None or c.n <= self.settings.max_chunk_s * facts.fs_hz:
            return False
        self._count("oversized_chunks", "oversized",
                    f"refused chunk seq={c.sequence}: {c.n} samples per axis "
                    f"({c.n / facts.fs_hz:.3g} s), more than max_chunk_s = "
                    f"{self.settings.max_chunk_s:g} s", out)
        if c.first_sample == self._next:
            self._next += c.n
            self._restart_window(f"the refused chunk seq={c.sequence}", self._next)
        return True

    def _late(self, c: Chunk, out: Events) -> None:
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
                        "window); its samples are not counted as dropped", out)
        else:
            self._count("duplicate_chunks", "duplicate",
                        f"chunk seq={c.sequence} (first sample {c.first_sample}) received "
                        "again; skipped", out)

    def _start_stream(self) -> None:
        self.counters["stream_starts"] += 1
        self._rule.new_run()
        self._next = None
        self._holes.clear()

    # --- analysing chunks in order ----------------------------------------------------------------

    def _accept(self, c: Chunk, stamp_ns: int, out: Events, hole: int = 0,
                new_stream: bool = False) -> None:
        # the facts by the metadata rule, and whether the source ran on
        facts, continuous = self._rule.take(c.first_sample) or (self.facts, True)
        self._next = c.first_sample + c.n
        if hole:
            self.counters["dropped_samples"] += hole
            self._holes.append([c.first_sample - hole, c.first_sample])
            self._count(None, "dropped",
                        f"{hole} samples missing before chunk seq={c.sequence} (first sample "
                        f"{c.first_sample}); counted in dropped_samples", out)
        if facts is None:
            self._problem = ("metadata", "waiting for stream metadata (sample rate, bearing, "
                                         "speed)")
            return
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
            return
        x = c.samples[self.settings.channel] / self.settings.rig.sensor_gain
        if c.n > 1 and x.min() == x.max():  # a dead sensor: no window is judged across it
            if self._constant_since is None:
                self._constant_since = c.first_sample
            self._restart_window(f"constant samples from sample {self._constant_since}",
                                 self._next)
            self._problem = ("constant", f"the signal is constant from sample "
                                         f"{self._constant_since} on (dead sensor?)")
            return
        if self._constant_since is not None:  # alive again
            self._constant_since = self._problem = None
        skip = min(c.n, max(0, self._window_start - c.first_sample))  # up to the hop grid
        speed = self._speeds.take(c.first_sample, c.n)
        pushed = self._monitor.push(x[skip:], first_sample=c.first_sample + skip,
                                    shaft_hz=None if speed is None else speed[skip:])
        out.notices += pushed.notices
        out.changes += pushed.changes
        for report in pushed.reports:
            self._problem = None
            out.updates.append(self._judge(report, c, stamp_ns, facts))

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
        update = Update(report, level, note, summary(level, report, note),
                        report.end_sample - window, report.end_sample, c.sequence, stamp_ns,
                        facts, dict(self.counters), baseline.describe() if baseline else "")
        self._last, self._last_s = update, self._clock()
        return update

    def _count(self, counter: str | None, kind: str, line: str, out: Events) -> None:
        """Count one trouble of a kind; the first of its kind is a notice."""
        if counter is not None:
            self.counters[counter] += 1
        if kind not in self._noted:
            self._noted.add(kind)
            out.notices.append(line + "; further ones are only counted")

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
        progress = self.calibrator.progress
        if kind == "calibrating" and progress is not None:
            values.update(progress.values())
        return Status(STALE, reason, values, (STALE, kind))

    def _stale_reason(self, now: float, arrived: float | None, silent: bool) -> tuple[str, str]:
        if arrived is None:
            return "waiting", "waiting for vibration data"
        if silent:
            return "silent", f"no vibration data for {now - arrived:.1f} s"
        busy, progress = self._busy_since, self.calibrator.progress
        if busy is not None and progress is not None:
            return "calibrating", progress.describe()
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

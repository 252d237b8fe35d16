"""The stream-monitoring core: chunks and stream metadata in, health updates and a status out.

Pure Python/NumPy, no ROS. The monitor node parses messages, queues them and hands them to a
:class:`StreamMonitor` (parse -> queue -> core -> publish); ``bearing-ros analyze`` replays a log
through the same class, so live and offline give the same updates on the same data. It owns:

**The metadata rule** (:class:`~bearing_ros.analysis.stream_facts.MetadataRule`): a chunk is
analysed with the latest metadata of its run that holds from its first sample on; without
metadata (or with ``use_stream_meta`` off), with the facts given at construction.

**Sample accounting** (:mod:`~bearing_ros.analysis.chunk_order`): chunks are placed by their
first sample; a swapped pair is put back in order, a hole counted (samples and chunks), a chunk
received again a duplicate however old, a chunk going back that the next one continues a new
run; the counters add up to the chunks sent.

**The window's life cycle.** The window starts afresh at a stream start, a restart of the source
(``continuous: false``), a change of the facts, a hole, and after a refused chunk; no window is
judged until a full window of contiguous samples has arrived after it. Windows start on a grid
of hops counted from the run's sample 0, so receivers that joined at different chunks (the live
monitor, a recorder) judge the same windows. A chunk longer than ``max_chunk_s`` (at the sample
rate of the metadata that holds for it) is refused (counted, one line), so no chunk costs more
than that much analysis. Metadata is checked field by field before it is taken
(:meth:`~bearing_ros.io.stream.StreamMeta.checked`); unusable metadata is counted, noted once and
changes nothing.

**The speed channel** (:mod:`~bearing_ros.analysis.speed_channel`): a chunk is analysed with the
shaft speed sent beside it, when it came; a chunk may wait for its speed until the next chunk.

**Health with hysteresis** (:mod:`~bearing_ros.analysis.health`): the published level moves only
when the last windows agree, or the clearance's interval is sure of it.

**The status** (:meth:`StreamMonitor.status`): the last update's level while updates keep
coming and the last chunk was not refused; STALE with the reason otherwise: no data (no chunk for
a chunk's length plus a hop), chunks refused (the last one received oversized or malformed, until
one is taken), machine stopped (rpm 0), constant samples (a dead sensor: no window is judged
across them), calibrating a new operating point (with its progress: the calibrator's
:class:`~bearing_ros.analysis.calibration.CalibrationProgress`, curve and run, in the message
and in ``calibration_*`` values), the analysis otherwise busy, a window still filling after a
restart, or a stream the analysis cannot take.

**Events are returned** (:class:`~bearing_ros.analysis.status.Events`). Every call that takes
input (:meth:`StreamMonitor.meta`, :meth:`~StreamMonitor.reject`, :meth:`~StreamMonitor.chunk`,
:meth:`~StreamMonitor.speed`, :meth:`~StreamMonitor.flush`) returns the events of that call: the
updates of the windows it judged, the notices (trouble: the first of each kind, which is then only
counted, every baseline refused, and each change of the input check: the signal starts or stops
contradicting the stated sample rate or speed; the caller logs a warning) and the changes (a
baseline set: the caller logs information). Nothing waits in the core for the caller to read and
clear; what it keeps is state: the ``counters`` and the kinds of trouble already noted. A
baseline asked for (:meth:`StreamMonitor.set_baseline`) is taken with the next judged window: the
call that judges it says what came of it.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ..io.stream import Chunk, MalformedChunk, StreamMeta
from .calibration import Baseline, Calibrator
from .chunk_order import ChunkOrder, Placed
from .estimator import HealthReport, baseline_clearance, check_baseline_clearance
from .health import HealthFilter
from .monitor import RollingMonitor
from .speed_channel import SpeedChannel
from .status import COUNTERS, REFUSED_COUNTERS, STALE, Events, Status, Update, summary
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
        self._notices: list[str] = []  # of the chunk order, until the call returns them
        self._order = ChunkOrder(self.counters, self._counted, self._rule.other_run_waits)
        # the state status() reads (single references, written here only)
        self._problem: tuple[str, str] | None = None  # (kind, reason) why windows are not judged
        self._refusing: str | None = None  # why the last chunk received was refused
        self._window_start = 0
        self._reset_reason = "the start of the stream"
        self._constant_since: int | None = None
        self._busy_since: float | None = None
        self._arrived_s: float | None = None
        self._receipts = False  # whether arrived() keeps the data clock (a node does)
        self._chunk_s = 0.0
        self._last: Update | None = None
        self._last_s: float | None = None
        self._speeds = SpeedChannel()
        self._waiting: tuple[Chunk, int] | None = None  # a chunk whose speed has not come yet
        self._baseline: Baseline | None = None  # carried to the next RollingMonitor
        self._mark: tuple[float, float, str] | None = None  # a mark made before one existed
        self._contradicted = False  # the last judged window's inputs were contradicted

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
            self._count("malformed_speed_chunks", "malformed:speed", str(exc), out)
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
            self._analyse(self._order.place(*waiting), out)

    def reject(self, error: MalformedChunk, speed: bool = False) -> Events:
        """Count a message that did not parse as a chunk (:func:`~bearing_ros.io.stream.
        parse_chunk`'s error; ``speed``: :func:`~bearing_ros.io.stream.parse_speed_chunk`'s,
        counted apart and no refused chunk)."""
        out = Events()
        seq = "unknown" if error.sequence is None else error.sequence
        line = f"skipping malformed {'speed ' if speed else ''}chunk seq={seq} ({error.kind}: " \
               f"{error})"
        if speed:
            self._count("malformed_speed_chunks", "malformed:speed", line, out)
            return out
        self._order.rejected(error.sequence)
        self._count("nonfinite_chunks" if error.kind == "nonfinite" else "malformed_chunks",
                    f"malformed:{error.kind}", line, out)
        self._refusing = line
        return out

    def arrived(self) -> None:
        """A vibration message arrived (call on receipt, before parsing and queueing, for every
        one: the status's data clock; once called, only these calls keep it, so that a worker
        catching up a backlog does not hide that the data stopped)."""
        self._arrived_s = self._clock()
        self._receipts = True

    def chunk(self, chunk: Chunk, stamp_ns: int = 0) -> Events:
        """Take one well-formed chunk; its events (the updates of every window it completes, in
        order)."""
        out = Events()
        self._busy_since = now = self._clock()
        if not self._receipts:  # no receipt clock (a log analysed): the data clock is this call's
            self._arrived_s = now if self._arrived_s is None else max(self._arrived_s, now)
        self.counters["chunks"] += 1
        try:
            if not self._refused(chunk, out):
                self._release(out)  # one that waited for its speed goes on without it
                if self._speeds.awaited(chunk.first_sample,
                                        stream_start=self._order.next is None):
                    self._waiting = (chunk, stamp_ns)  # its speed may come just after it
                else:
                    self._analyse(self._order.place(chunk, stamp_ns), out)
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
        self._analyse(self._order.flush(), out)

    # --- refusing chunks -------------------------------------------------------------------------

    def _refused(self, c: Chunk, out: Events) -> bool:
        """Refuse a chunk longer than ``max_chunk_s`` (at the sample rate of the metadata that
        holds for it, else of the facts in force) before it costs anything; the stream runs on
        past it when it was the next one."""
        facts = self._rule.peek(c.first_sample) or self.facts
        if facts is None or c.n <= self.settings.max_chunk_s * facts.fs_hz:
            return False
        line = (f"refused chunk seq={c.sequence}: {c.n} samples per axis "
                f"({c.n / facts.fs_hz:.3g} s at {facts.fs_hz:g} Hz), more than max_chunk_s = "
                f"{self.settings.max_chunk_s:g} s")
        self._count("oversized_chunks", "oversized", line, out)
        self._refusing = line
        self._chunk_s = c.n / facts.fs_hz  # it came: the next one is due after it
        was_next = c.first_sample == self._order.next
        placed = self._order.refused(c)
        if was_next:
            self._restart_window(f"the refused chunk seq={c.sequence}", self._order.next)
        self._analyse(placed, out)
        return True

    # --- analysing chunks in order ----------------------------------------------------------------

    def _analyse(self, placed: list[Placed], out: Events) -> None:
        out.notices += self._notices  # the chunk order's, from placing them
        self._notices.clear()
        for p in placed:
            if p.new_stream:
                self.counters["stream_starts"] += 1
                self._rule.new_run()
            self._accept(p.chunk, p.stamp_ns, out, p.hole, p.new_stream)

    def _accept(self, c: Chunk, stamp_ns: int, out: Events, hole: int = 0,
                new_stream: bool = False) -> None:
        # the facts by the metadata rule, and whether the source ran on
        facts, continuous = self._rule.take(c.first_sample) or (self.facts, True)
        self._refusing = None  # a chunk taken: the refusals, if any, are over
        end = c.first_sample + c.n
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
            self._restart_window(f"constant samples from sample {self._constant_since}", end)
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
        if pushed.baseline_taken is not None:
            out.baseline_taken = pushed.baseline_taken
        for report in pushed.reports:
            self._problem = None
            self._check_inputs(report, out)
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
        self._contradicted = False  # new facts: judged afresh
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

    def _check_inputs(self, report: HealthReport, out: Events) -> None:
        """A notice when the signal starts (or stops) contradicting the stream's facts (its
        sample rate or speed): once per change, not per window; such windows get no
        clearance (:func:`~bearing_ros.analysis.estimator.assess`)."""
        contradicted = report.inputs.startswith("contradicted")
        if contradicted != self._contradicted:
            self._contradicted = contradicted
            at = f"from the window ending at sample {report.end_sample}"
            out.notices.append(f"inputs {report.inputs} {at}; no clearance while it lasts"
                               if contradicted else
                               f"the signal agrees with the stated inputs again {at}")

    def _count(self, counter: str | None, kind: str, line: str, out: Events) -> None:
        """Count one trouble of a kind; the first of its kind is a notice."""
        self._counted(counter, kind, line)
        out.notices += self._notices
        self._notices.clear()

    def _counted(self, counter: str | None, kind: str, line: str) -> None:
        """:meth:`_count` without the call's events at hand (the chunk order's): the notice
        waits in ``_notices`` for the call to return it."""
        if counter is not None:
            self.counters[counter] += 1
        if kind not in self._noted:
            self._noted.add(kind)
            self._notices.append(line + "; further ones are only counted")

    # --- the status -------------------------------------------------------------------------------

    def status(self) -> Status:
        """What the monitor says now (see the module docstring); safe from another thread."""
        now = self._clock()
        hop = self.settings.hop_s
        last, last_s, arrived = self._last, self._last_s, self._arrived_s
        counters = {k: str(v) for k, v in self.counters.items()}
        chunk_s = self._chunk_s or hop  # a hop while no chunk's length is known
        due = max(2 * hop, chunk_s + hop)
        silent = arrived is None or now - arrived > chunk_s + hop
        if last is not None and not silent and self._refusing is None and now - last_s <= due:
            values = dict(last.values())
            values.update(counters)
            return Status(last.level, last.message, values, (last.level, ""), last)
        # an overdue update with no chunk for one and a half chunks: the data stopped
        silent = silent or now - arrived > 1.5 * chunk_s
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
        refusing = self._refusing
        if refusing is not None:
            refused = sum(self.counters[k] for k in REFUSED_COUNTERS)
            return "refused", f"refusing the chunks ({refused} so far): {refusing}"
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
        next_sample = self._order.next
        if facts is not None and next_sample is not None:
            have = max(0, next_sample - start) / facts.fs_hz
            if have < self.settings.window_s:
                return "filling", (f"filling the window after {self._reset_reason}: "
                                   f"{have:.2f} of {self.settings.window_s:g} s")
        last_s = self._last_s
        late = now - (last_s if last_s is not None else arrived)
        return "behind", f"no update for {late:.1f} s (the analysis is behind the stream)"

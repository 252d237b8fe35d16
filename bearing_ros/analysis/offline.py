"""Offline analysis: a signal file or a recorded log, with the facts the file states.

:func:`analyze_file` judges a whole record (:func:`~bearing_ros.analysis.estimator.
assess_record`); :func:`analyze_log` replays a log's vibration stream, metadata and chunks in the
order they were logged, through the monitor's own core
(:class:`~bearing_ros.analysis.stream_monitor.StreamMonitor`), so it gives the updates the live
monitor gave on the same data.

**The metadata rule.** Every operating fact a file states about itself (sample rate, unit,
bearing incl. a custom geometry, speed, load, sensor noise, spall width and depth) is used. The
user (:class:`Options`) supplies what the file does not state; a value the user gives that
contradicts the file's is an error naming both, unless ``override_meta`` (``--override-meta``)
says to use the user's. What neither gives takes the model's default (load, spall size, bearing
6206, noise 0); the sample rate and the speed have no default. Reads through
:mod:`bearing_ros.io`; no ROS.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..io.records import UNITS, float_or_none, read_record, select_channel, to_si
from ..io.stream import (CHANNELS, MAX_ABS_M_S2, Chunk, MalformedChunk, StreamMeta, parse_chunk,
                         parse_speed_chunk)
from ..limits import ANALYSED_RPM, LIMITS
from ..physics.bearing import Bearing, bearing_from_mapping, catalogue, get_bearing
from ..physics.model import Operating
from ..physics.rig import Rig
from .calibration import Baseline, Calibrator
from .diagnostics import Analysis
from .diagnostics_config import DiagnosticsConfig
from . import estimator
from .estimator import HealthReport, assess_record
from .spectra import check_signal
from .status import Events, Update
from .stream_facts import MonitorSettings, StreamFacts
from .stream_monitor import StreamMonitor

DEFAULT_BEARING = "6206"


@dataclass(frozen=True)
class Options:
    """What the user states about a file; None means "take it from the file".

    Attributes:
        bearing: the bearing's geometry.
        fs_hz: sample rate, Hz.
        rpm: shaft speed, rev/min.
        load_n: radial load, N.
        noise_rms: sensor noise of the record, m/s^2.
        defect_width_mm, defect_depth_mm: spall size the fault curves assume, mm.
        channel: axis of a two-axis record (``x`` or ``y``).
        units: unit of the samples (``m/s^2`` or ``g``).
        scale: m/s^2 (or ``units``) per unit of the samples, applied first (e.g. a WAV's full
            scale); None: not given.
        band_hz: fixed demodulation band, Hz (None: kurtogram with guard).
        use_model: False for the fault lines alone (no calibration, no clearance).
        override_meta: use the values given here where they contradict the file's.
        rig: the rig assumed (structure of the curves, sensor gain dividing the samples); a
            file never states it (a simulated record's ``rig`` entry is the simulation's truth,
            which an analysis of a real rig would not know either).
    """

    bearing: Bearing | None = None
    fs_hz: float | None = None
    rpm: float | None = None
    load_n: float | None = None
    noise_rms: float | None = None
    defect_width_mm: float | None = None
    defect_depth_mm: float | None = None
    channel: str = "y"
    units: str | None = None
    scale: float | None = None
    band_hz: tuple[float, float] | None = None
    use_model: bool = True
    override_meta: bool = False
    rig: Rig = Rig()


@dataclass(frozen=True)
class Settings:
    """What the analysis runs with, from the options and the file."""

    bearing: Bearing
    fs_hz: float
    rpm: float
    load_n: float
    noise_rms: float
    defect_width_mm: float
    defect_depth_mm: float
    channel: int
    config: DiagnosticsConfig
    unit: str = "m/s^2"
    """The samples' unit: m/s^2, or what raw samples are (``full scale (16-bit PCM)``)."""
    origin: dict[str, str] = field(default_factory=dict, compare=False)
    """Where a fact neither the file stated nor the user gave came from, by name (``bearing``,
    ``rpm``, ``load_n``, ``noise_rms``, ``defect_width_mm``, ``defect_depth_mm``):
    :data:`DEFAULTED`, or what it was inferred from (``the speed channel's mean``); the report
    marks them."""

    def facts(self) -> StreamFacts:
        return StreamFacts(self.fs_hz, self.bearing, self.rpm, self.load_n, self.noise_rms,
                           self.defect_width_mm, self.defect_depth_mm, "options")


@dataclass(frozen=True)
class Stated:
    """What a file says about itself (None: it does not say)."""

    fs_hz: float | None = None
    units: str | None = None
    bearing: Bearing | None = None
    rpm: float | None = None
    load_n: float | None = None
    noise_rms: float | None = None
    defect_width_mm: float | None = None
    defect_depth_mm: float | None = None


FACTS = (("fs_hz", "--fs"), ("rpm", "--rpm"), ("load_n", "--load-n"),
         ("noise_rms", "--noise-rms"), ("defect_width_mm", "--defect-width-mm"),
         ("defect_depth_mm", "--defect-depth-mm"))
"""The numeric facts and the options that give them."""


def _same_number(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def _same_bearing(a: Bearing, b: Bearing) -> bool:
    """Same geometry (names aside; to 1e-9, a geometry survives a mm round trip so)."""
    da, db = a.as_dict_mm(), b.as_dict_mm()
    return all(_same_number(float(da[k]), float(db[k])) for k in da if k != "name")


def _agree(path: Path, option: str, given: Any, stated: Any, override: bool,
           same: Callable[[Any, Any], bool], show: Callable[[Any], str] = str) -> Any:
    """One fact by the metadata rule: the file's, the user's where the file is silent."""
    if given is None:
        return stated
    if stated is None or override or same(given, stated):
        return given
    raise ValueError(f"{path}: {option} {show(given)} contradicts the file's {show(stated)}; "
                     f"pass --override-meta to use {show(given)}")


def resolve(options: Options, stated: Stated, path: Path) -> Stated:
    """The facts of a file by the metadata rule (still None where neither gives one).

    Raises:
        ValueError: naming both values when an option contradicts the file.
    """
    override = options.override_meta
    values = {name: _agree(path, option, getattr(options, name), getattr(stated, name),
                           override, _same_number, lambda v: f"{v:g}")
              for name, option in FACTS}
    units = _agree(path, "--units", options.units, stated.units, override,
                   lambda a, b: a == b)
    bearing = _agree(path, "--bearing", options.bearing, stated.bearing, override,
                     _same_bearing, lambda b: f"{b.name!r}")
    return Stated(units=units, bearing=bearing, **values)


DEFAULTED = "default"
"""The :attr:`Settings.origin` of a fact that took the model's default."""


def settings_from(options: Options, path: Path, facts: Stated,
                  origin: dict[str, str] | None = None) -> Settings:
    """Defaults for what the rule left open (named in the settings' ``origin``, with the
    facts ``origin`` says were inferred), and the range checks.

    Raises:
        ValueError: naming the file when it does not give what the analysis needs.
    """
    if facts.fs_hz is None:
        raise ValueError(f"{path}: the file does not give its sample rate; pass --fs HZ")
    if facts.rpm is None:
        raise ValueError(f"{path}: the file does not give the speed; pass --rpm RPM")
    op = Operating()
    load = op.load_n if facts.load_n is None else facts.load_n
    width = op.defect_width_mm if facts.defect_width_mm is None else facts.defect_width_mm
    depth = op.defect_depth_mm if facts.defect_depth_mm is None else facts.defect_depth_mm
    noise = 0.0 if facts.noise_rms is None else facts.noise_rms
    if options.scale is not None and (not math.isfinite(options.scale) or options.scale == 0):
        raise ValueError(f"--scale must be a finite non-zero number, got {options.scale}")
    fs = LIMITS["record_fs_hz"].check(f"{path}: the sample rate", facts.fs_hz)
    band = options.band_hz
    if band is not None and band[1] > fs / 2:
        raise ValueError(f"--band {band[0]:g} {band[1]:g} reaches above fs/2 = {fs / 2:g} Hz")
    for name, value in (("load_n", load), ("defect_width_mm", width),
                        ("defect_depth_mm", depth), ("noise_rms", noise)):
        LIMITS[name].check(name, value)
    origin = dict(origin or {})
    origin.update({name: DEFAULTED for name in ("bearing", "load_n", "noise_rms",
                                                "defect_width_mm", "defect_depth_mm")
                   if getattr(facts, name) is None})
    return Settings(facts.bearing or get_bearing(DEFAULT_BEARING), fs,
                    ANALYSED_RPM.check(f"{path}: the speed", facts.rpm), load, noise, width, depth,
                    CHANNELS.index(options.channel), DiagnosticsConfig(band_hz=band),
                    origin=origin)


def stated_by_record(meta: dict[str, Any], fs_hz: float | None, units: str | None,
                     path: Path) -> Stated:
    """What a record's metadata (as ``bearing-ros simulate`` writes it) says.

    Raises:
        ValueError: naming the file when its bearing geometry is broken.
    """
    operating = meta.get("operating") or {}
    geometry = meta.get("bearing")
    bearing = None
    if isinstance(geometry, dict):
        name = str(geometry.get("name", path.stem))
        try:
            bearing = bearing_from_mapping(name, {k: v for k, v in geometry.items()
                                                  if k != "name"})
        except ValueError as exc:
            raise ValueError(f"{path}: the file's bearing is unusable ({exc})") from None
        if name in catalogue() and _same_bearing(bearing, get_bearing(name)):
            bearing = get_bearing(name)  # the catalogue's, bit for bit (as the stream's)
    return Stated(fs_hz, units, bearing, float_or_none(operating.get("rpm")),
                  float_or_none(operating.get("load_n")),
                  float_or_none(meta.get("noise_rms_m_s2")),
                  float_or_none(operating.get("defect_width_mm")),
                  float_or_none(operating.get("defect_depth_mm")))


def analyze_file(path: Path, options: Options, calibrator: Calibrator, *,
                 baseline: Baseline | None = None, baseline_clearance: str | None = None
                 ) -> tuple[np.ndarray, Settings, Analysis, HealthReport]:
    """Fault, clearance and health of a signal file (``.npy``, ``.npz``, ``.csv``, ``.wav``).

    Samples without a physical unit (integer PCM as a fraction of full scale, integer counts:
    :attr:`~bearing_ros.io.records.Record.raw`) become m/s^2 only by ``options.scale`` or
    ``options.units``; without either they are analysed as they are, for the fault lines alone
    (no clearance, which needs m/s^2), and the report says so.

    A record with a speed channel (``speed_rpm``) is analysed with it: over shaft angle when it
    varies by more than ``family_slip`` (then without a clearance).

    ``baseline``: estimate the clearance relative to it; ``baseline_clearance`` (a clearance in
    um or an ISO class of the file's bearing, :func:`~bearing_ros.analysis.estimator.
    baseline_clearance`): this file is the baseline (the report's ``baseline``; see
    :func:`~bearing_ros.analysis.estimator.assess_record`).

    Returns the analysed samples (m/s^2, or raw), the settings used, the analysis and the report.
    """
    record = read_record(path)
    stated = stated_by_record(record.meta, record.fs_hz, record.units, path)
    facts = resolve(options, stated, path)
    origin = {}
    if facts.rpm is None and record.speed_rpm is not None:  # the speed channel gives it
        facts = replace(facts, rpm=float(np.mean(record.speed_rpm)))
        origin["rpm"] = "the speed channel's mean"
    s = settings_from(options, path, facts, origin)
    unscaled = bool(record.raw) and options.scale is None and facts.units is None
    scale = 1.0 if options.scale is None else options.scale
    x = to_si(select_channel(record, options.channel, path), facts.units, scale, path) \
        / options.rig.sensor_gain
    try:
        check_signal(x, s.fs_hz)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    peak = float(np.abs(x).max())
    if peak > MAX_ABS_M_S2 and not unscaled:
        raise ValueError(f"{path}: holds a sample of {peak:.3g} m/s^2, beyond the "
                         f"{MAX_ABS_M_S2:g} m/s^2 any sensor gives (wrong --units or --scale?)")
    given = None if baseline_clearance is None else \
        estimator.baseline_clearance(baseline_clearance, s.bearing)
    analysis, report = assess_record(x, s.fs_hz, s.bearing, s.rpm, s.load_n, channel=s.channel,
                                     noise_rms=s.noise_rms, defect_width_mm=s.defect_width_mm,
                                     defect_depth_mm=s.defect_depth_mm, config=s.config,
                                     calibrator=calibrator,
                                     use_model=options.use_model and not unscaled,
                                     structure=options.rig.structure,
                                     shaft_hz=None if record.speed_rpm is None
                                     else record.speed_rpm / 60.0, baseline=baseline,
                                     baseline_clearance_um=None if given is None else given[0],
                                     baseline_clearance_sd_um=0.0 if given is None else given[1])
    if unscaled:
        s = replace(s, unit=record.raw)
        report = replace(report, reasons=(
            f"samples in {record.raw}, not m/s^2: fault lines only, no clearance, amplitudes in "
            "that unit; give --scale (m/s^2 per unit) or --units",
            *report.reasons))
    return x, s, analysis, report


# --- logs -----------------------------------------------------------------------------------------

def stated_by_meta(meta: StreamMeta) -> Stated:
    """What stream metadata says (:class:`StreamFacts` fields and its unit).

    Raises:
        ValueError: when the metadata does not make a bearing or an operating point.
    """
    f = StreamFacts.from_meta(meta)
    return Stated(f.fs_hz, meta.units, f.bearing, f.rpm, f.load_n, f.noise_rms,
                  f.defect_width_mm, f.defect_depth_mm)


def _with_options(meta: StreamMeta, stated: Stated, options: Options, path: Path) -> StreamMeta:
    """The metadata with the user's values where the rule takes them."""
    facts = resolve(options, stated, path)
    operating = dict(meta.operating, rpm=facts.rpm, load_n=facts.load_n,
                     defect_width_mm=facts.defect_width_mm,
                     defect_depth_mm=facts.defect_depth_mm)
    return replace(meta, fs_hz=facts.fs_hz, bearing=facts.bearing.as_dict_mm(),
                   operating=operating, noise_rms=facts.noise_rms)


@dataclass(frozen=True)
class LogAnalysis:
    """The monitor's updates over a log.

    Attributes:
        updates: every update, in order (as the live monitor published them).
        counters: the stream's counters at the end (:data:`~bearing_ros.analysis.status.
            COUNTERS`).
        notices: the core's notices over the log, in order: one line per kind of trouble met,
            and one per baseline the model refused.
        samples: the last window's samples, m/s^2.
        settings: the facts of the last update.
        metas: the stream metadata as logged (before the options apply), with its publication
            time, ns (for a simulator the truth: the set clearance over time).
        first_stamp_ns: publication time of the first chunk, ns.
        baseline: the baseline in force at the end (the one given, or the first judged window
            taken as one: ``baseline_clearance``; None: none, or the model refused it, which a
            notice says).
    """

    updates: list[Update]
    counters: dict[str, int]
    notices: list[str]
    samples: np.ndarray
    settings: Settings
    metas: list[tuple[int, StreamMeta]]
    first_stamp_ns: int
    baseline: Baseline | None = None


def analyze_log(path: Path, options: Options, calibrator: Calibrator,
                settings: MonitorSettings | None = None,
                baseline: Baseline | None = None,
                baseline_clearance: str | None = None) -> LogAnalysis:
    """The monitor's core over a recorded stream (see the module docstring); ``settings``
    default to the monitor node's, with ``options``' channel, band and model choice;
    ``baseline``: every window estimated relative to it; ``baseline_clearance`` (a clearance in
    um or an ISO class, as the monitor's ``baseline`` parameter takes it): the first judged
    window is the baseline at that clearance, as a live monitor marks it
    (:meth:`~bearing_ros.analysis.stream_monitor.StreamMonitor.set_baseline`; an ISO class once
    the metadata has given the bearing).

    Raises:
        ValueError: naming the file for a bad log, a contradicting option, too little data, or
            a baseline clearance that is none (or an ISO class with no bearing stated).
    """

    from ..io.mcap import McapLog, decode_float64_multiarray, iter_stream

    settings = replace(settings or MonitorSettings(), channel=CHANNELS.index(options.channel),
                       use_model=options.use_model,
                       config=DiagnosticsConfig(band_hz=options.band_hz), rig=options.rig)
    no_meta = Stated(units="m/s^2")  # the stream's unit, by its format
    fallback = None  # the facts without metadata, with what took a default
    if options.fs_hz is not None and options.rpm is not None:
        fallback = settings_from(options, path, resolve(options, no_meta, path))
    gain = (1.0 if options.scale is None else options.scale) \
        * UNITS[resolve(options, no_meta, path).units]
    core = StreamMonitor(settings, calibrator, fallback=fallback and fallback.facts())
    core.baseline = baseline

    def mark(text: str | None) -> str | None:
        """Mark ``text`` as the baseline's clearance once the stream's facts are known (before
        that no window is judged, and an ISO class has no bearing); what is left to mark."""
        if text is None or core.facts is None:
            return text
        try:
            core.set_baseline(text)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        return None

    pending = mark(baseline_clearance)
    events = Events()  # of every call, in order
    metas: list[tuple[int, StreamMeta]] = []
    first_stamp_ns: int | None = None
    tail: deque[np.ndarray] = deque()
    log = McapLog(path)
    for message in iter_stream(log):
        if message.kind == "meta":
            try:
                meta = StreamMeta.from_json(message.data)
                stated = stated_by_meta(meta)
            except ValueError:  # unusable: the core counts it
                events += core.meta(message.data)
                continue
            metas.append((message.publish_time_ns, meta))
            events += core.meta(_with_options(meta, stated, options, path))
            pending = mark(pending)
            continue
        if message.kind == "speed":
            try:
                speed = parse_speed_chunk(*decode_float64_multiarray(message.data))
            except ValueError as exc:  # MalformedChunk too
                events += core.reject(exc if isinstance(exc, MalformedChunk)
                                      else MalformedChunk("layout", str(exc)), speed=True)
                continue
            events += core.speed(speed.first_sample, speed.samples[0])
            continue
        if first_stamp_ns is None:
            first_stamp_ns = message.publish_time_ns
        try:
            chunk = parse_chunk(*decode_float64_multiarray(message.data))
        except MalformedChunk as exc:
            events += core.reject(exc)
            continue
        except ValueError as exc:  # not CDR of the type at all
            events += core.reject(MalformedChunk("layout", str(exc)))
            continue
        if gain != 1.0:
            chunk = Chunk(chunk.first_sample, chunk.sequence, chunk.samples * gain)
        events += core.chunk(chunk, message.publish_time_ns)
        tail.append(chunk.samples[settings.channel])
        while sum(t.size for t in tail) - tail[0].size >= _window(core):
            tail.popleft()  # keep the last window's samples, for the plot
    events += core.flush()
    updates = events.updates
    if pending is not None:
        raise ValueError(f"{path}: baseline {pending!r}: the log states no bearing (no "
                         "metadata; give --bearing with --fs and --rpm)")
    if core.counters["chunks"] == 0:
        raise ValueError(f"{path}: no vibration chunks in the log")
    if not updates:
        raise ValueError(f"{path}: no full analysis window in the log ("
                         + "; ".join([core.status().message, *events.notices]) + ")")
    f = updates[-1].facts
    last = Settings(f.bearing, f.fs_hz, f.rpm, f.load_n, f.noise_rms, f.defect_width_mm,
                    f.defect_depth_mm, settings.channel, settings.config,
                    origin=fallback.origin if fallback and f.source == "options" else {})
    x = np.concatenate(list(tail))[-_window(core):]
    notices = events.notices + ([log.damage_note] if log.damage_note else [])
    return LogAnalysis(updates, dict(core.counters), notices, x, last, metas,
                       first_stamp_ns if first_stamp_ns is not None else updates[0].stamp_ns,
                       core.baseline)



def _window(core: StreamMonitor) -> int:
    facts = core.facts
    return int(round(core.settings.window_s * (facts.fs_hz if facts else 1.0)))

"""Fitted rigs against real records they were not fitted on (``bearing-ros bench-rig``).

A rig file fitted by ``bearing-ros fit-rig`` on one healthy record (:mod:`bearing_ros.analysis.
rigfit`) is simulated at the speed of each real record of its rig (the manifest's ``rpm``), the
fit's load and clearance (its ``fitted_on``) and, for a fault record, the record's own spall
(:func:`spall_width_mm` of the manifest's ``fault_size``), and the pair is compared
(:data:`BENCHES` lists the rigs and records). Both signals are taken at the rig's working rate
(``fitted_on.work_fs_hz``: the real record resampled to it, :func:`~bearing_ros.analysis.rigfit.
resample`), over the same :data:`SECONDS` seconds (the first of the real record; the simulation
after :data:`SETTLE_S` s), in the record's units (the simulation's m/s^2 divided by the unit's
size, :data:`~bearing_ros.io.records.UNITS`; a record of unstated units is in the unit the rig
was fitted in). Simulations use the fixed seed :data:`SEED` and cage slip :data:`CAGE_SLIP`.

Per pair (:func:`judge`), each a ratio sim/real unless stated, with its target:

- fault records: the RMS over :data:`BAND_HZ` (x1.5; on a rig whose units are not stated, the
  RMS over the healthy record's at that speed, real and simulated alike, ``relative``), the
  kurtosis over that band (x1.5), the centre of the kurtogram's best cell as the analysis
  searches it (:func:`~bearing_ros.analysis.kurtogram.search_bands`; relative difference 25 %),
  the fault line's ratio to its local background (BPFO or BPFI, as
  :func:`~bearing_ros.analysis.diagnostics.analyze` measures it; x3);
- healthy records: the band RMS (x1.3) and the log-spectral distance over :data:`LSD_BAND_HZ`
  with the Welch spectra smoothed over :data:`LSD_SMOOTH_HZ` (3 dB);
- every record: the lines' call (``analyze`` without the model, as ``bench-real`` calls) on the
  real and the simulated record, and whether they agree.

Nothing is tuned: a rig and a record are compared as they are.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..analysis.diagnostics import analyze
from ..analysis.kurtogram import search_bands
from ..analysis.rigfit import resample, welch_psd
from ..analysis.spectra import Spectrum, squared_envelope_spectrum
from ..io.labelled import LabelledRecord, read_folder
from ..io.records import UNITS
from ..physics.bearing import Bearing, get_bearing
from ..physics.integrator import simulate
from ..physics.model import Operating, make_model
from ..physics.rig import load_rig_file

BAND_HZ = (200.0, 5000.0)
"""The band of the RMS and the kurtosis, Hz."""
LSD_BAND_HZ = (100.0, 5000.0)
LSD_SMOOTH_HZ = 200.0
"""The log-spectral distance's band and smoothing, Hz (docs/rig.md)."""
SECONDS = 3.0
"""Seconds compared of each record and simulated (CWRU's records hold 10 s)."""
SETTLE_S = 0.2
SEED = 2
CAGE_SLIP = 0.01
DEPTH_MM = 0.2794
"""Spall depth: CWRU's 0.011 in EDM holes (HIT-SM's is not stated: taken alike). It caps the
ball's drop into the spall, which at these widths stays below it (0.14 mm at 2.05 mm)."""
PROFILE = "geometric"
"""The spall profile simulated (the ball's drop follows its path over the edges)."""
TARGETS: dict[str, tuple[str, float]] = {
    "rms": ("ratio", 1.5), "rms_relative": ("ratio", 1.5), "kurtosis": ("ratio", 1.5),
    "kurtogram_centre": ("relative", 0.25), "line_ratio": ("ratio", 3.0),
    "healthy_rms": ("ratio", 1.3), "lsd_db": ("at_most", 3.0), "call": ("same", 0.0)}
"""Each metric's kind of target and its bound (a ratio within x bound either way, a relative
difference within bound, a value at most bound, the same call)."""
FAMILY = {"outer": "bpfo", "inner": "bpfi"}


@dataclass(frozen=True)
class Bench:
    """A rig's bench: its rig file (under ``config/rigs``), its folder under the data folder,
    the healthy and fault records compared (the manifest's ``record``), and whether its levels
    are compared relative to the healthy record at the same speed (units not stated); ``shown``:
    the records of ``--figure``, one healthy, one outer, one inner."""

    name: str
    rig_file: str
    folder: str
    healthy: tuple[str, ...]
    faults: tuple[str, ...]
    shown: tuple[str, ...]
    relative: bool = False


BENCHES: tuple[Bench, ...] = (
    Bench("cwru", "cwru_drive_end.yaml", "cwru", ("97",),
          ("130", "197", "234", "105", "169", "209"), ("97", "130", "105")),
    Bench("hit_sm_sq", "hit_sm_sq.yaml", "hit_sm",
          ("SQ_Normal_600", "SQ_Normal_900", "SQ_Normal_1200"),
          ("SQ_OR5_600", "SQ_OR5_900", "SQ_OR5_1200", "SQ_IR5_600", "SQ_IR5_900", "SQ_IR5_1200"),
          ("SQ_Normal_900", "SQ_OR5_900", "SQ_IR5_900"), relative=True),
)


def band_limited(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float]) -> np.ndarray:
    """``x`` with every FFT bin outside ``band_hz`` (Hz) and its mean removed (zero phase)."""
    spec = np.fft.rfft(x - x.mean())
    f = np.fft.rfftfreq(x.size, 1.0 / fs_hz)
    spec[(f < band_hz[0]) | (f > band_hz[1])] = 0.0
    return np.fft.irfft(spec, x.size)


def rms_kurtosis(x: np.ndarray) -> tuple[float, float]:
    """RMS (units of ``x``) and kurtosis ``mean x^4 / mean(x^2)^2`` (3 for Gaussian noise, 1.5
    for a sine; 0 for a zero signal) of ``x`` about zero."""
    m2 = float(np.mean(x * x))
    return math.sqrt(m2), float(np.mean(x ** 4) / m2 ** 2) if m2 > 0 else 0.0


def log_spectral_distance(pa: np.ndarray, pb: np.ndarray, freqs_hz: np.ndarray,
                          band_hz: tuple[float, float], smooth_hz: float = 0.0) -> float:
    """RMS over ``band_hz`` of ``10 log10(pa / pb)``, dB, for two power spectra on the grid
    ``freqs_hz`` (uniform), each first smoothed by a moving mean over ``smooth_hz`` (0: none)."""
    if smooth_hz > 0:
        k = max(1, int(round(smooth_hz / (freqs_hz[1] - freqs_hz[0]))))
        w = np.ones(k) / k
        pa, pb = np.convolve(pa, w, "same"), np.convolve(pb, w, "same")
    sel = (freqs_hz >= band_hz[0]) & (freqs_hz <= band_hz[1])
    d = 10.0 * np.log10(np.maximum(pa[sel], 1e-300) / np.maximum(pb[sel], 1e-300))
    return float(np.sqrt(np.mean(d * d)))


def judged(metric: str, value: float | str | None, real: str = "") -> bool | None:
    """Whether ``value`` of ``metric`` meets its target (:data:`TARGETS`; for ``call``: whether
    the call ``value`` is ``real``'s); None when not measured."""
    kind, bound = TARGETS[metric]
    if value is None:
        return None
    if kind == "same":
        return value == real
    v = float(value)
    if kind == "ratio":
        return 1.0 / bound <= v <= bound
    return abs(v) <= bound


def target_text(metric: str) -> str:
    """The target as a person reads it: ``x1.5``, ``25 %``, ``<= 3``, ``same``."""
    kind, bound = TARGETS[metric]
    return {"ratio": f"x{bound:g}", "relative": f"{100 * bound:g} %", "at_most": f"<= {bound:g}",
            "same": "same"}[kind]


def spall_width_mm(fault_size: str, condition: str, bearing: Bearing) -> float:
    """The spall width (mm) of a manifest's ``fault_size``: ``0.007 in ...`` (CWRU's hole
    diameter) or ``... 5 deg of raceway circumference`` (HIT-SM: that share of the faulted race's
    raceway circumference, from ``bearing``).

    Raises:
        ValueError: for a text that states neither.
    """
    inches = re.match(r"\s*(\d+(?:\.\d+)?)\s*in\b", fault_size)
    if inches:
        return float(inches.group(1)) * 25.4
    deg = re.search(r"(\d+(?:\.\d+)?)\s*deg", fault_size)
    if deg and condition in FAMILY:
        diameter = bearing.outer_raceway if condition == "outer" else bearing.inner_raceway
        return float(deg.group(1)) / 360.0 * math.pi * diameter * 1e3
    raise ValueError(f"fault_size {fault_size[:60]!r} states no width (in) or angle (deg)")


@dataclass(frozen=True)
class Measures:
    """One signal's measures: band RMS (its units) and kurtosis, the kurtogram cell's centre
    (Hz), the fault family's line ratio (NaN for a healthy record), the lines' call, the
    analysis band (Hz), the Welch PSD (units^2/Hz at :func:`~bearing_ros.analysis.rigfit.
    welch_psd`'s frequencies) and the squared envelope spectrum in ``envelope_band_hz``."""

    rms: float
    kurtosis: float
    kurtogram_centre_hz: float
    line_ratio: float
    call: str
    band_hz: tuple[float, float]
    psd: np.ndarray
    envelope: Spectrum


def measure(x: np.ndarray, fs_hz: float, record: LabelledRecord,
            envelope_band_hz: tuple[float, float] | None = None) -> Measures:
    """:class:`Measures` of ``x`` at ``fs_hz`` as the record ``record`` (its bearing, speed and
    condition); the envelope spectrum in ``envelope_band_hz`` (default: the analysis band)."""
    rms, kurt = rms_kurtosis(band_limited(x, fs_hz, BAND_HZ))
    lo, hi = search_bands(x, fs_hz, 1)[0]
    a = analyze(x, fs_hz, record.bearing, record.rpm)
    family = FAMILY.get(record.condition)
    ratio = a.lines[family].ratio if family else math.nan
    env = squared_envelope_spectrum(x, fs_hz, envelope_band_hz or a.band_hz)
    return Measures(rms, kurt, 0.5 * (lo + hi), ratio, a.decision.fault, a.band_hz,
                    welch_psd(x, fs_hz)[1], env)


@dataclass(frozen=True)
class Case:
    """One real record and how its rig is simulated for it: the bench's name, the rig file, the
    record, the spall width (mm; 0 for a healthy record), the seconds compared, whether its
    levels are relative (:attr:`Bench.relative`) and whether ``--figure`` shows it."""

    bench: str
    rig_path: Path
    record: LabelledRecord
    width_mm: float
    seconds: float = SECONDS
    relative: bool = False
    shown: bool = False


@dataclass(frozen=True)
class Pair:
    """A case's real and simulated measures at the working rate ``fs_hz``, the log-spectral
    distance (dB) and the PSD's frequencies (Hz); ``error`` where the record could not be read
    or judged."""

    case: Case
    fs_hz: float = 0.0
    real: Measures | None = None
    sim: Measures | None = None
    lsd_db: float = math.nan
    freqs_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    error: str = ""


FITTED_KEYS = ("work_fs_hz", "load_n", "clearance_um", "bearing")
"""What the bench reads of a rig file's ``fitted_on`` (``fit-rig`` writes them)."""


def simulated(case: Case) -> tuple[np.ndarray, float]:
    """The case's rig simulated for its record (y, the load direction), in the record's units,
    and the rig's working rate, Hz.

    Raises:
        ValueError: for a rig file whose ``fitted_on`` lacks one of :data:`FITTED_KEYS`.
    """
    rig = load_rig_file(case.rig_path)
    fitted = json.loads(rig.fitted_on or "{}")
    absent = [k for k in FITTED_KEYS if k not in fitted]
    if absent:
        raise ValueError(f"{case.rig_path.name}: fitted_on has no {', '.join(absent)} (a rig "
                         "file written by fit-rig has them)")
    fs = float(fitted["work_fs_hz"])
    r = case.record
    op = Operating(rpm=r.rpm, load_n=float(fitted["load_n"]),
                   clearance_um=float(fitted["clearance_um"]), condition=r.condition,
                   defect_width_mm=case.width_mm or Operating().defect_width_mm,
                   defect_depth_mm=DEPTH_MM, defect_profile=PROFILE)
    model = make_model(get_bearing(str(fitted["bearing"])), op, rig.structure)
    y = simulate(model, case.seconds, fs, settle_s=SETTLE_S, seed=SEED, cage_slip=CAGE_SLIP,
                 realism=rig.realism)[1]
    return rig.sensor_gain * y / UNITS.get(r.units, 1.0), fs


def compare(case: Case) -> Pair:
    """The case's record and its simulation measured (see the module docstring)."""
    try:
        y, fs = simulated(case)
        x = resample(case.record.samples(), case.record.fs_hz, fs)
        n = y.size
        if x.size < n:
            raise ValueError(f"{case.record.path}: holds {x.size / fs:.2f} s, less than the "
                             f"{case.seconds:g} s compared")
        real = measure(x[:n], fs, case.record)
        sim = measure(y, fs, case.record, real.band_hz)
    except (ValueError, OSError) as exc:
        return Pair(case, error=str(exc))
    freqs = welch_psd(y, fs)[0]
    lsd = log_spectral_distance(sim.psd, real.psd, freqs, LSD_BAND_HZ, LSD_SMOOTH_HZ)
    return Pair(case, fs, real, sim, lsd, freqs)


def cases(data: str | Path, rigs_dir: Path, seconds: float = SECONDS,
          benches: Sequence[Bench] = BENCHES) -> tuple[list[Case], list[str]]:
    """The cases of ``benches`` whose records ``data`` holds (folders under it), and one line
    for each folder or record that is absent."""
    out, missing = [], []
    for b in benches:
        folder = Path(data) / b.folder
        try:
            records, _ = read_folder(folder)
        except ValueError as exc:
            missing.append(f"{b.name}: {exc}; its {len(b.healthy) + len(b.faults)} records "
                           "skipped")
            continue
        by_name = {r.record: r for r in records if r.role == "target"}
        for name in (*b.healthy, *b.faults):
            r = by_name.get(name)
            if r is None or not r.path.is_file():
                missing.append(f"{b.name}: record {name} is not in {folder}"
                               + ("" if r is None else f" ({r.path.name} absent)"))
                continue
            try:
                width = 0.0 if r.condition == "normal" else \
                    spall_width_mm(r.extra.get("fault_size", ""), r.condition, r.bearing)
            except ValueError as exc:
                missing.append(f"{b.name}: record {name}: {exc}")
                continue
            out.append(Case(b.name, rigs_dir / b.rig_file, r, width, seconds, b.relative,
                            name in b.shown))
    return out, missing


def _plain(m: Measures) -> dict[str, Any]:
    """The measures a report shows (NaN as None)."""
    return {"rms": m.rms, "kurtosis": m.kurtosis, "kurtogram_centre_hz": m.kurtogram_centre_hz,
            "line_ratio": None if math.isnan(m.line_ratio) else m.line_ratio, "call": m.call,
            "band_hz": list(m.band_hz)}


def _ratio(sim: float, real: float) -> float | None:
    return sim / real if real > 0 and math.isfinite(sim / real) else None


def judge(pairs: Sequence[Pair]) -> list[dict[str, Any]]:
    """One row per pair: the bench, record, condition, rpm, spall width, the real and simulated
    measures, and each metric's value, target and whether it is met (None: not measured)."""
    healthy = {(p.case.bench, p.case.record.rpm): p for p in pairs
               if not p.error and p.case.record.condition == "normal"}
    rows = []
    for p in pairs:
        c, r = p.case, p.case.record
        row: dict[str, Any] = {"bench": c.bench, "record": r.record, "condition": r.condition,
                               "rpm": r.rpm, "spall_width_mm": round(c.width_mm, 4),
                               "seconds": c.seconds, "fs_hz": p.fs_hz, "error": p.error}
        if p.error:
            rows.append(row)
            continue
        a, s = p.real, p.sim
        assert a is not None and s is not None
        row["real"], row["sim"] = _plain(a), _plain(s)
        values: dict[str, Any] = {}
        if r.condition == "normal":
            values["healthy_rms"] = _ratio(s.rms, a.rms)
            values["lsd_db"] = p.lsd_db
        else:
            if c.relative:
                h = healthy.get((c.bench, r.rpm))
                values["rms_relative"] = None if h is None else _ratio(
                    s.rms / h.sim.rms, a.rms / h.real.rms)  # type: ignore[union-attr]
            else:
                values["rms"] = _ratio(s.rms, a.rms)
            values["kurtosis"] = _ratio(s.kurtosis, a.kurtosis)
            values["kurtogram_centre"] = s.kurtogram_centre_hz / a.kurtogram_centre_hz - 1.0
            values["line_ratio"] = _ratio(s.line_ratio, a.line_ratio)
        values["call"] = s.call
        row["metrics"] = {m: {"value": v, "target": target_text(m),
                              "met": judged(m, v, a.call)} for m, v in values.items()}
        rows.append(row)
    return rows


def summary(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, int]]:
    """Per metric (and ``all``): how many rows measured it and how many met its target."""
    out: dict[str, dict[str, int]] = {}
    for row in rows:
        for m, v in row.get("metrics", {}).items():
            if v["met"] is None:
                continue
            for key in (m, "all"):
                d = out.setdefault(key, {"met": 0, "measured": 0})
                d["measured"] += 1
                d["met"] += bool(v["met"])
    return {k: out[k] for k in sorted(out, key=lambda k: (k == "all", k))}


def report(pairs: Sequence[Pair], missing: Sequence[str]) -> dict[str, Any]:
    """The bench as one JSON-able dict: the settings, the rows (:func:`judge`), the counts
    (:func:`summary`) and the records left out (one line each)."""
    rows = judge(pairs)
    return {"settings": {"band_hz": list(BAND_HZ), "lsd_band_hz": list(LSD_BAND_HZ),
                         "lsd_smooth_hz": LSD_SMOOTH_HZ, "seconds": pairs[0].case.seconds
                         if pairs else SECONDS, "settle_s": SETTLE_S, "seed": SEED,
                         "cage_slip": CAGE_SLIP, "spall_depth_mm": DEPTH_MM,
                         "spall_profile": PROFILE,
                         "rigs": {p.case.bench: p.case.rig_path.name for p in pairs}},
            "rows": rows, "summary": summary(rows), "missing": list(missing)}


def _shown(metric: str, value: Any) -> str:
    if value is None:
        return "-"
    if metric == "kurtogram_centre":
        return f"{100 * value:+.0f}%"
    if metric == "lsd_db":
        return f"{value:.1f}dB"
    return f"x{value:.3g}"


def text(rep: dict[str, Any]) -> str:
    """The report as a table: one line per record, each metric's value, target and ``ok`` or
    ``NO`` (met or not), then the counts and the records left out."""
    lines = []
    for row in rep["rows"]:
        head = f"{row['bench']:<10} {row['record']:<15} {row['condition']:<7} {row['rpm']:>6g}"
        if row["error"]:
            lines.append(f"{head}  not judged: {row['error']}")
            continue
        cells = [(f"call {row['real']['call']}/{v['value']}" if m == "call" else
                  f"{m} {_shown(m, v['value'])} ({v['target']})") + " "
                 + {True: "ok", False: "NO", None: "-"}[v["met"]]
                 for m, v in row["metrics"].items()]
        lines.append(f"{head}  " + " | ".join(cells))
    lines.append("met: " + ", ".join(f"{k} {v['met']}/{v['measured']}"
                                     for k, v in rep["summary"].items()))
    lines += [f"skipped: {m}" for m in rep["missing"]]
    return "\n".join(lines)

"""The paper's parameter study: a grid of clearance, load, speed and condition (:mod:`.grid`), its
indicators, and how well each indicator tracks clearance.

Pure NumPy/SciPy, no ROS. Every case is simulated with the compiled batch integrator
(:func:`bearing_ros.physics.batch.simulate_batch`, all cores) and analysed with
:func:`bearing_ros.analysis.diagnostics.analyze` on the vertical sensor axis (``y``, the load
direction, as the monitor does), in m/s^2. The study's questions:

* **Per case** (one CSV row): the operating point, the fault call, every feature of
  :func:`bearing_ros.analysis.diagnostics.feature_names` (time-domain RMS, kurtosis, crest factor
  and peak in m/s^2 or dimensionless; spectral entropy; spectral centroid in Hz; squared-envelope
  line amplitudes ``<line>_amp`` in (m/s^2)^2 and their ratios to background), and the amplitudes of
  the shaft, BPFO and BPFI lines in the plain amplitude spectrum of the whole record,
  ``spectrum_<line>_amp`` in m/s^2 (:func:`spectrum_line_amplitudes`, an adapter over the
  diagnostics' spectrum and line search), and the definitions a paper's claim may rest on
  instead of the monitor's (:func:`other_definitions`): the BPFO and BPFI lines of the plain
  envelope spectrum (``|z|``, not ``|z|^2``), ``plain_envelope_<line>_amp`` in m/s^2, and the
  spectral centroid over the full band 0-fs/2, ``centroid_full_hz`` (the monitor's is 0-2 kHz).
* **Per indicator and condition** (the JSON summary): the Spearman rank correlation of the
  indicator with clearance over the clearance axis, at every (speed, load) of the grid, and its
  summary over those points. :func:`indicator_ranking` orders the indicators by the magnitude of
  the mean correlation, i.e. by how consistently they move one way with clearance at every load
  and speed; the monitor's clearance estimator takes its indicators from that ranking.

The analysis uses the diagnostics' defaults with two exceptions (:func:`sweep_config`):

* one fixed demodulation band for every case, the diagnostics' default resonance band
  (:func:`~bearing_ros.analysis.kurtogram.default_resonance_band`, 4.3-10.2 kHz at 25.6 kHz,
  holding the model's housing and sensor modes). With the kurtogram's choice the band, hence the
  scale of every envelope amplitude, jumps between neighbouring cases (by up to ~600x at 1500 rpm,
  outer race), which would make envelope amplitudes incomparable across the grid;
* no mains harmonics are masked: the simulated signal has no mains, and the 60 Hz mask covers
  the 6206's BPFO at 1000 rpm (59.85 Hz), where the line then reads about 6x too low.
"""

from __future__ import annotations

import csv
import inspect
import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..analysis.diagnostics import Analysis, analyze, feature_names, min_duration_s
from ..analysis.diagnostics_config import DiagnosticsConfig
from ..analysis.indicators import INDICATORS, Moments, indicators
from ..analysis.kurtogram import default_resonance_band
from ..analysis.lines import measure_lines
from ..analysis.spectra import amplitude_spectrum, plain_envelope_spectrum
from ..io.stream import CHANNELS
from ..physics.bearing import Bearing, fault_frequencies
from ..physics.model import CONDITIONS, Model, Operating, Structure
from .grid import DEFAULT_DURATION_S, DEFAULT_SETTLE_S, Grid

CHANNEL = CHANNELS.index("y")
"""Row of the simulated (2, n) signal that is analysed: the vertical (load) axis."""
SWEEP_DIAGNOSTICS = DiagnosticsConfig(mains_hz=())
"""Diagnostics settings of the study but the band: the defaults, without mains masking."""
BLOCK_CASES = 48
"""Cases integrated per batch call (bounds memory; the progress callback runs once per block)."""

SPECTRUM_LINES: tuple[str, ...] = ("fr", "bpfo", "bpfi")
"""Lines whose plain-spectrum amplitude is added to each case (``spectrum_<line>_amp``)."""
TIME_DOMAIN: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "peak")
"""Tracked indicators computed from the waveform; every other tracked one is spectral."""
PLAIN_ENVELOPE_LINES: tuple[str, ...] = ("bpfo", "bpfi")
"""Lines whose plain-envelope amplitude is added to each case (``plain_envelope_<line>_amp``)."""
DEFINITIONS: tuple[str, ...] = (*(f"plain_envelope_{n}_amp" for n in PLAIN_ENVELOPE_LINES),
                                "centroid_full_hz")
"""The other definitions' columns (:func:`other_definitions`)."""
TRACKED: tuple[str, ...] = INDICATORS + ("fr_amp", "bpfo_amp", "bpfi_amp") + tuple(
    f"spectrum_{name}_amp" for name in SPECTRUM_LINES) + DEFINITIONS
"""Indicators whose rank correlation with clearance the summary reports."""
UNITS: dict[str, str] = {
    "rms": "m/s^2", "peak": "m/s^2", "kurtosis": "1", "crest_factor": "1", "entropy": "1",
    "centroid_hz": "Hz", "fr_amp": "(m/s^2)^2", "bpfo_amp": "(m/s^2)^2", "bpfi_amp": "(m/s^2)^2",
    **{f"spectrum_{name}_amp": "m/s^2" for name in SPECTRUM_LINES},
    **{f"plain_envelope_{name}_amp": "m/s^2" for name in PLAIN_ENVELOPE_LINES},
    "centroid_full_hz": "Hz",
}
"""Unit of every tracked indicator (envelope lines are squared-envelope amplitudes)."""
STRONG_RHO = 0.8
"""|rho| from which a point counts as tracking clearance strongly."""
MIN_CLEARANCES = 3
"""Fewest clearance values for which a rank correlation is reported."""
KEYS = ("condition", "rpm", "load_n", "clearance_um")
"""The columns that identify a case."""


# --- one case -----------------------------------------------------------------------------------

def sweep_config(fs_hz: float) -> DiagnosticsConfig:
    """:data:`SWEEP_DIAGNOSTICS` demodulating every case in the default resonance band at fs_hz."""
    return replace(SWEEP_DIAGNOSTICS, band_hz=default_resonance_band(fs_hz))


def spectrum_line_amplitudes(x: np.ndarray, fs_hz: float, bearing: Bearing, rpm: float,
                             config: DiagnosticsConfig = SWEEP_DIAGNOSTICS) -> dict[str, float]:
    """Amplitudes of :data:`SPECTRUM_LINES` in the plain amplitude spectrum of ``x``, units of x.

    One Hann-windowed segment over the whole record (resolution 1 / duration), searched with the
    diagnostics' line search (:func:`~bearing_ros.analysis.lines.measure_lines`, at the stated
    speed: the simulation's is exact) exactly as the envelope lines are. Keys
    ``spectrum_<line>_amp``.
    """
    spectrum = amplitude_spectrum(x, fs_hz, segment_s=x.size / fs_hz)
    lines = measure_lines(spectrum, fault_frequencies(bearing, rpm), 1.0, config.mains_hz,
                          config.mains_tolerance)
    return {f"spectrum_{name}_amp": lines[name].amplitude for name in SPECTRUM_LINES}


def other_definitions(x: np.ndarray, fs_hz: float, analysis: Analysis, bearing: Bearing,
                      rpm: float, config: DiagnosticsConfig) -> dict[str, float]:
    """The :data:`DEFINITIONS` of ``x`` (``analysis`` its :func:`~bearing_ros.analysis.
    diagnostics.analyze` with ``config``): the :data:`PLAIN_ENVELOPE_LINES` in the plain
    envelope spectrum of ``config``'s band (:func:`~bearing_ros.analysis.spectra.
    plain_envelope_spectrum`, the same line search as the squared one), m/s^2, and the spectral
    centroid of the analysis' Welch amplitude spectrum over 0 .. fs/2, Hz."""
    lines = measure_lines(plain_envelope_spectrum(x, fs_hz, config.band_hz),
                          fault_frequencies(bearing, rpm), 1.0, config.mains_hz,
                          config.mains_tolerance)
    full = indicators(Moments.of(x), analysis.spectrum, None)
    return {**{f"plain_envelope_{n}_amp": lines[n].amplitude for n in PLAIN_ENVELOPE_LINES},
            "centroid_full_hz": full["centroid_hz"]}


def case_row(operating: Operating, analysis: Analysis,
             extra: Mapping[str, float]) -> dict[str, Any]:
    """One CSV row: the case, the fault call, every diagnostics feature and ``extra``."""
    return {"condition": operating.condition, "rpm": operating.rpm, "load_n": operating.load_n,
            "clearance_um": operating.clearance_um, "fault": analysis.decision.fault,
            "fault_confidence": analysis.decision.confidence,
            **{name: analysis.features[name] for name in feature_names()}, **extra}


def columns() -> list[str]:
    """The CSV header, in :func:`case_row` order."""
    return [*KEYS, "fault", "fault_confidence", *feature_names(),
            *(f"spectrum_{name}_amp" for name in SPECTRUM_LINES), *DEFINITIONS]


# --- the run ------------------------------------------------------------------------------------

@dataclass
class SweepResult:
    """What a run produced.

    Attributes:
        grid, bearing, structure: the study's inputs.
        duration_s, settle_s, fs_hz: record length, discarded start-up, sample rate.
        config: the diagnostics settings (:func:`sweep_config`).
        rows: one :func:`case_row` per case, in :meth:`Grid.cases` order.
        reference_signals: per condition, the analysed axis (m/s^2) at :meth:`Grid.reference`.
        reference_analyses: per (condition, clearance_um), the analysis at the reference speed
            and load (the spectra of Figs. 4 and 6).
        simulate_s, analyze_s: wall-clock time spent integrating and analysing, s.
    """

    grid: Grid
    bearing: Bearing
    structure: Structure
    duration_s: float
    settle_s: float
    fs_hz: float
    config: DiagnosticsConfig
    rows: list[dict[str, Any]] = field(default_factory=list)
    reference_signals: dict[str, np.ndarray] = field(default_factory=dict)
    reference_analyses: dict[tuple[str, float], Analysis] = field(default_factory=dict)
    simulate_s: float = 0.0
    analyze_s: float = 0.0


def check_duration(grid: Grid, bearing: Bearing, duration_s: float, settle_s: float) -> None:
    """Refuse a record too short for the analysis at the grid's slowest speed, or a bad settle.

    Raises:
        ValueError: with the shortest acceptable ``--duration-s``.
    """
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"--duration-s must be a positive number of seconds, got {duration_s:g}")
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ValueError(f"--settle-s must be a non-negative number of seconds, got {settle_s:g}")
    need = min_duration_s(fault_frequencies(bearing, min(grid.rpm)), SWEEP_DIAGNOSTICS)
    if duration_s < need:
        raise ValueError(f"--duration-s {duration_s:g} is too short: the analysis at "
                         f"{min(grid.rpm):g} rpm needs at least {need:.3g} s")


def run_sweep(grid: Grid, bearing: Bearing, *, duration_s: float = DEFAULT_DURATION_S,
              settle_s: float = DEFAULT_SETTLE_S, structure: Structure | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepResult:
    """Simulate and analyse every case of ``grid``.

    Cases are integrated :data:`BLOCK_CASES` at a time with
    :func:`~bearing_ros.physics.batch.simulate_batch` at its default sample rate (noise-free, no
    cage slip: the paper's deterministic model), ``settle_s`` discarded, then ``duration_s``
    analysed. ``progress(done, total)`` is called after every block.

    Raises:
        ValueError: for a record too short for the analysis (checked before any work).
    """
    # numba loads here, not at import: every bearing-ros command imports this module for --help.
    from ..physics.batch import simulate_batch

    check_duration(grid, bearing, duration_s, settle_s)
    fs_hz = inspect.signature(simulate_batch).parameters["fs_hz"].default
    config = sweep_config(fs_hz)
    structure = structure or Structure()
    result = SweepResult(grid, bearing, structure, duration_s, settle_s, fs_hz, config)
    ref_rpm, ref_load, ref_clearance = grid.reference()
    cases = grid.cases()
    for start in range(0, len(cases), BLOCK_CASES):
        block = cases[start:start + BLOCK_CASES]
        t0 = time.perf_counter()
        signals = simulate_batch([Model(bearing, structure, op) for op in block],
                                 duration_s, fs_hz, settle_s=settle_s)[:, CHANNEL]
        t1 = time.perf_counter()
        for op, x in zip(block, signals):
            analysis = analyze(x, fs_hz, bearing, op.rpm, config)
            extra = {**spectrum_line_amplitudes(x, fs_hz, bearing, op.rpm, config),
                     **other_definitions(x, fs_hz, analysis, bearing, op.rpm, config)}
            result.rows.append(case_row(op, analysis, extra))
            if (op.rpm, op.load_n) == (ref_rpm, ref_load):
                result.reference_analyses[(op.condition, op.clearance_um)] = analysis
                if op.clearance_um == ref_clearance:
                    result.reference_signals[op.condition] = x.copy()
        result.simulate_s += t1 - t0
        result.analyze_s += time.perf_counter() - t1
        if progress is not None:
            progress(len(result.rows), len(cases))
    return result


# --- rank correlation with clearance ------------------------------------------------------------

def _rho(clearance: np.ndarray, values: np.ndarray) -> float:
    """Spearman's rho of values over clearance; NaN when either is constant or not finite."""
    from scipy import stats  # 0.3 s to load: not at import (see run_sweep)

    if not np.all(np.isfinite(values)) or np.ptp(values) == 0 or np.ptp(clearance) == 0:
        return math.nan
    return float(stats.spearmanr(clearance, values).statistic)


def spearman_summary(rows: Iterable[Mapping[str, Any]],
                     indicators: Sequence[str] = TRACKED) -> dict[str, Any]:
    """How well each indicator tracks clearance, per condition.

    For every condition, speed and load with at least :data:`MIN_CLEARANCES` clearances, rho is
    Spearman's rank correlation of the indicator with clearance (``scipy.stats.spearmanr``). Per
    condition and indicator the summary holds every point's rho and ``mean_rho``,
    ``median_rho``, ``min_rho``, ``max_rho``, ``mean_abs_rho``, ``strong_share`` (share of
    points with ``|rho| >= STRONG_RHO``) and ``n_points``. An indicator constant over clearance
    at a point has an undefined rho (``null``, counted in ``n_undefined``), taken as 0 in the
    means: it does not track clearance there.

    Returns:
        ``{"conditions": {cond: {indicator: {...}}}, "domains": {...}}``; ``conditions`` is empty
        when no point has enough clearances.
    """
    groups: dict[tuple[str, float, float], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["condition"], row["rpm"], row["load_n"]), []).append(row)
    out: dict[str, dict[str, Any]] = {}
    order = {c: i for i, c in enumerate(CONDITIONS)}
    for (cond, rpm, load), members in sorted(groups.items(), key=lambda g: (order[g[0][0]],
                                                                           *g[0][1:])):
        members = sorted(members, key=lambda r: r["clearance_um"])
        if len(members) < MIN_CLEARANCES:
            continue
        clearance = np.array([r["clearance_um"] for r in members], dtype=float)
        for name in indicators:
            rho = _rho(clearance, np.array([r[name] for r in members], dtype=float))
            entry = out.setdefault(cond, {}).setdefault(name, {"unit": UNITS.get(name, ""),
                                                               "points": []})
            entry["points"].append({"rpm": rpm, "load_n": load,
                                    "rho": None if math.isnan(rho) else rho})
    for per_indicator in out.values():
        for entry in per_indicator.values():
            rhos = np.array([0.0 if p["rho"] is None else p["rho"] for p in entry["points"]])
            entry.update(n_points=int(rhos.size),
                         n_undefined=sum(p["rho"] is None for p in entry["points"]),
                         mean_rho=float(rhos.mean()), median_rho=float(np.median(rhos)),
                         min_rho=float(rhos.min()), max_rho=float(rhos.max()),
                         mean_abs_rho=float(np.abs(rhos).mean()),
                         strong_share=float(np.mean(np.abs(rhos) >= STRONG_RHO)))
    return {"conditions": out, "domains": domain_comparison(out)}


def domain_comparison(per_condition: Mapping[str, Mapping[str, Mapping[str, Any]]]
                      ) -> dict[str, dict[str, Any]]:
    """Per condition, the best time-domain and the best spectral indicator by ``|mean_rho|``."""
    out = {}
    for cond, per_indicator in per_condition.items():
        best = {}
        for domain in ("time", "frequency"):
            names = [n for n in per_indicator if (n in TIME_DOMAIN) == (domain == "time")]
            if names:
                top = max(names, key=lambda n: abs(per_indicator[n]["mean_rho"]))
                best[domain] = {"indicator": top,
                                "abs_mean_rho": abs(per_indicator[top]["mean_rho"]),
                                "mean_abs_rho": per_indicator[top]["mean_abs_rho"]}
        out[cond] = best
    return out


def indicator_ranking(summary: Mapping[str, Any]) -> dict[str, list[tuple[str, float]]]:
    """Indicators per condition, best clearance tracker first, as (name, |mean rho|).

    ``summary`` is :func:`spearman_summary`'s result, e.g. the ``spearman`` entry of a
    ``summary.json`` written by ``bearing-ros sweep``. ``|mean rho|`` rewards an indicator that
    moves the same way with clearance at every speed and load; one that rises at some loads and
    falls at others scores low, since a monitor could not read clearance from it without knowing the
    load.
    """
    return {cond: sorted(((name, abs(entry["mean_rho"])) for name, entry in per.items()),
                         key=lambda item: -item[1])
            for cond, per in summary["conditions"].items()}


# --- files --------------------------------------------------------------------------------------

def write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> None:
    """One row per case, header :func:`columns`; floats with full precision."""
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns())
        writer.writeheader()
        writer.writerows(rows)


def read_csv(path: Path) -> list[dict[str, Any]]:
    """Rows written by :func:`write_csv`, numbers as floats."""
    with open(path, newline="") as fh:
        return [{k: (v if k in ("condition", "fault") else float(v)) for k, v in row.items()}
                for row in csv.DictReader(fh)]


def summary_document(result: SweepResult) -> dict[str, Any]:
    """The JSON summary: settings, timings, the rank correlations and the ranking."""
    summary = spearman_summary(result.rows)
    return {
        "bearing": result.bearing.as_dict_mm(),
        "grid": result.grid.as_dict(),
        "cases": len(result.rows),
        "duration_s": result.duration_s,
        "settle_s": result.settle_s,
        "fs_hz": result.fs_hz,
        "channel": CHANNELS[CHANNEL],
        "diagnostics": dict(result.config.__dict__),
        "reference_point": dict(zip(("rpm", "load_n", "clearance_um"), result.grid.reference())),
        "simulate_s": result.simulate_s,
        "analyze_s": result.analyze_s,
        "spearman": summary,
        "ranking": {c: [[n, s] for n, s in r] for c, r in indicator_ranking(summary).items()},
    }


def write_summary(document: Mapping[str, Any], path: Path) -> None:
    with open(path, "w") as fh:
        json.dump(document, fh, indent=1)
        fh.write("\n")


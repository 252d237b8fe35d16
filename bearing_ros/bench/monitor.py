"""Cost of one rolling monitor update, and the accuracy grid (``bearing-ros bench-monitor``).

Without ``--grid``: a :class:`~bearing_ros.analysis.monitor.RollingMonitor` (1 s window, 0.25 s hop,
25.6 kHz, 6206 at 1500 rpm / 1600 N) is fed a simulated outer-race record with sensor noise; once
its curves are cached, every hop is timed (analysis, fault decision, clearance estimate, health).
Target: under 5 ms per update. Then the cost of a chunk's size: the same
:data:`CHUNK_BENCH_S` of data pushed through the window's analysis as 0.1 s chunks and as one
chunk, alternately, best of :data:`CHUNK_BENCH_REPEATS` each; their ratio is 1 for a cost linear
in chunk size.

With ``--grid``: the issue's accuracy grid. For every speed x load x condition x clearance a record
is simulated with sensor noise (seed and start time differ from the calibration's) and judged by
:func:`~bearing_ros.analysis.estimator.assess_record` at known speed and load; it prints the fault
accuracy and, per condition, the clearance mean absolute error and the share of true values inside
the reported interval.

With ``--mismatch``: the issue-11 grid (:func:`run_mismatch`): records of rigs that differ from
the one the monitor assumes (sensor gain, housing damping, contact damping, housing mass, load,
spall width), outer and inner race, clearances between the calibration's nodes: the share of
honest cases (no estimate, or the truth inside the 95 % interval), the share answered, and the MAE
and interval width of the answered.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from ..defaults import CHUNK_S, FS_HZ, HOP_S, WINDOW_S
from ..physics.bearing import Bearing
from ..physics.model import Operating, Structure, make_model
from ..physics.rig import noise_generator, sensor_output

if TYPE_CHECKING:
    from ..analysis.calibration import Baseline, Calibrator
    from ..analysis.estimator import HealthReport

GRID_RPM = (1500.0, 1800.0)
GRID_LOAD_N = (800.0, 1600.0)
GRID_CLEARANCE_UM = tuple(float(c) for c in np.linspace(0.0, 100.0, 9))
"""0, 12.5, ... 100 um: half on the calibration's 5 um nodes, half between them."""
GRID_NOISE_RMS = 0.5
"""Sensor noise of the grid records, m/s^2 (about the healthy bearing's own level)."""
GRID_DURATION_S = 2.0
GRID_SETTLE_S = 0.55
GRID_SEED = 777
EXPECTED_FAULT = {"normal": "none", "outer": "outer", "inner": "inner"}
BENCH_CONDITIONS = tuple(EXPECTED_FAULT)
"""The conditions of the monitor's grid (those with an expected call above)."""


@dataclass(frozen=True)
class CaseResult:
    """One grid case: truth and what the monitor said."""

    rpm: float
    load_n: float
    condition: str
    clearance_um: float
    fault: str
    fault_confidence: float
    estimate_um: float
    low_um: float
    high_um: float

    @property
    def fault_right(self) -> bool:
        return self.fault == EXPECTED_FAULT[self.condition]

    @property
    def error_um(self) -> float:
        return self.estimate_um - self.clearance_um

    @property
    def covered(self) -> bool:
        return self.low_um <= self.clearance_um <= self.high_um


def evaluate_point(bearing: Bearing, calibrator: Calibrator, rpm: float, load_n: float,
                   conditions: Sequence[str],
                   clearances_um: Sequence[float], *, noise_rms: float = GRID_NOISE_RMS,
                   duration_s: float = GRID_DURATION_S, settle_s: float = GRID_SETTLE_S,
                   seed: int = GRID_SEED, fs_hz: float = FS_HZ,
                   record_noise_rms: float | None = None, cage_slip: float = 0.0,
                   defect_width_mm: float = Operating.defect_width_mm) -> list[CaseResult]:
    """Simulate and judge every condition x clearance at one speed and load (Y axis).

    The monitor is told ``noise_rms`` and assumes the default spall; ``record_noise_rms``,
    ``cage_slip`` and ``defect_width_mm`` make the records differ from that (model mismatch).
    """
    from ..analysis.estimator import assess_record
    from ..physics.batch import simulate_batch

    cases = [(c, k) for c in conditions for k in clearances_um]
    models = [make_model(bearing, Operating(rpm=rpm, load_n=load_n, condition=c, clearance_um=k,
                                            defect_width_mm=defect_width_mm))
              for c, k in cases]
    settle = int(round(settle_s * fs_hz))
    records = simulate_batch(models, duration_s + settle / fs_hz, fs_hz,
                             noise_rms=noise_rms if record_noise_rms is None else record_noise_rms,
                             seed=seed, cage_slip=cage_slip)[:, 1, settle:]
    out = []
    for (condition, clearance), x in zip(cases, records):
        _, report = assess_record(x, fs_hz, bearing, rpm, load_n, noise_rms=noise_rms,
                                  calibrator=calibrator)
        out.append(CaseResult(rpm, load_n, condition, clearance, report.fault,
                              report.fault_confidence, report.clearance_um,
                              report.clearance_um_low, report.clearance_um_high))
    return out


def summarize(results: Sequence[CaseResult]) -> dict[str, object]:
    """Fault accuracy overall; per condition the cases without a clearance, and over those with
    one the clearance MAE, largest error, coverage and mean interval width."""
    summary: dict[str, object] = {
        "cases": len(results),
        "fault_accuracy": sum(r.fault_right for r in results) / len(results),
        "fault_wrong": [f"{r.condition} {r.clearance_um:g} um {r.rpm:g} rpm {r.load_n:g} N -> "
                        f"{r.fault}" for r in results if not r.fault_right],
    }
    for condition in BENCH_CONDITIONS:
        every = [r for r in results if r.condition == condition]
        rows = [r for r in every if np.isfinite(r.estimate_um)]
        summary[f"no_estimate_{condition}"] = len(every) - len(rows)
        if not rows:
            continue
        errors = np.array([r.error_um for r in rows])
        summary[f"mae_um_{condition}"] = float(np.abs(errors).mean())
        summary[f"max_error_um_{condition}"] = float(np.abs(errors).max())
        summary[f"coverage_{condition}"] = sum(r.covered for r in rows) / len(rows)
        summary[f"interval_width_um_{condition}"] = float(np.mean([r.high_um - r.low_um
                                                                   for r in rows]))
    return summary


def run_grid(bearing: Bearing, calibrator: Calibrator, **mismatch: float) -> dict[str, object]:
    """The whole grid; ``mismatch``: see :func:`evaluate_point`."""
    results: list[CaseResult] = []
    t0 = time.perf_counter()
    for rpm in GRID_RPM:
        for load in GRID_LOAD_N:
            results += evaluate_point(bearing, calibrator, rpm, load, BENCH_CONDITIONS,
                                      GRID_CLEARANCE_UM, **mismatch)
    summary = summarize(results)
    summary.update({"bearing": bearing.name, "rpm": list(GRID_RPM), "load_n": list(GRID_LOAD_N),
                    "clearance_um": list(GRID_CLEARANCE_UM), "noise_rms": GRID_NOISE_RMS,
                    "duration_s": GRID_DURATION_S, **mismatch,
                    "wall_s": time.perf_counter() - t0})
    return summary


CHUNK_BENCH_S = 64.0
CHUNK_BENCH_REPEATS = 2


def run_chunk_bench(bearing: Bearing, x: np.ndarray) -> dict[str, object]:
    """Seconds per second of data of the window analysis, 0.1 s chunks against one chunk of
    ``x`` (Y axis, m/s^2, :data:`CHUNK_BENCH_S` long), measured alternately."""
    from ..analysis.rolling import RollingAnalyzer

    small = int(round(CHUNK_S * FS_HZ))

    def push(chunk: int) -> float:
        analyzer = RollingAnalyzer(FS_HZ, bearing, Operating.rpm)
        t = time.perf_counter()
        for i in range(0, x.size, chunk):
            analyzer.push(x[i:i + chunk], first_sample=i)
        return time.perf_counter() - t

    best = {small: math.inf, x.size: math.inf}
    for _ in range(CHUNK_BENCH_REPEATS):
        for chunk in best:
            best[chunk] = min(best[chunk], push(chunk))
    duration = x.size / FS_HZ
    return {"chunk_bench_s": duration,
            f"analysis_s_per_s_chunks_{CHUNK_S:g}s": best[small] / duration,
            f"analysis_s_per_s_one_{duration:g}s_chunk": best[x.size] / duration,
            "one_chunk_vs_small_chunks": best[x.size] / best[small]}


def run_update_bench(bearing: Bearing, calibrator: Calibrator, updates: int
                     ) -> dict[str, object]:
    from ..analysis.monitor import RollingMonitor
    from ..physics.integrator import simulate

    rpm, load = Operating.rpm, Operating.load_n
    hop_s, window_s = HOP_S, WINDOW_S
    x = simulate(make_model(bearing, Operating(condition="outer")), window_s + 2.0,
                 FS_HZ, noise_rms=GRID_NOISE_RMS, seed=1)[1]
    monitor = RollingMonitor(FS_HZ, bearing, rpm, load, window_s, hop_s,
                             noise_rms=GRID_NOISE_RMS, calibrator=calibrator)
    t0 = time.perf_counter()
    monitor.prepare(("normal", "outer"))
    calibration_s = time.perf_counter() - t0
    n_hop = monitor.analyzer.hop_samples
    monitor.push(x[: monitor.analyzer.window_samples])
    hops = [x[i:i + n_hop] for i in range(monitor.analyzer.window_samples, x.size - n_hop + 1,
                                          n_hop)]
    times = []
    for k in range(updates):
        t = time.perf_counter()
        reports = monitor.push(hops[k % len(hops)]).reports
        times.append(time.perf_counter() - t)
        assert len(reports) == 1
    times_ms = sorted(1e3 * t for t in times)
    return {
        "update_ms_median": statistics.median(times_ms),
        "update_ms_p95": times_ms[int(0.95 * (len(times_ms) - 1))],
        "update_ms_max": times_ms[-1],
        "target_ms": 5.0,
        "updates": updates,
        "window_s": window_s, "hop_s": hop_s, "fs_hz": FS_HZ,
        "calibration_s": calibration_s,
        "fault": reports[0].fault, "clearance_um": reports[0].clearance_um,
        **run_chunk_bench(bearing, simulate(make_model(bearing, Operating(condition="outer")),
                                            CHUNK_BENCH_S, FS_HZ,
                                            noise_rms=GRID_NOISE_RMS, seed=2)[1]),
        "load_average_1min": os.getloadavg()[0],
    }


# --- the mismatch grid (issue 11) -----------------------------------------------------------------

MISMATCH_CONDITIONS = ("outer", "inner")
MISMATCH_CLEARANCE_UM = (7.5, 27.5, 52.5, 77.5, 97.5)
"""True clearances of the mismatch grid, um: all between the calibration's 5 um nodes."""
MISMATCH_SEED = 9191
BASELINE_CLEARANCE_UM = 12.5
"""Clearance of the baseline records, um: a new 6206 in ISO class CN (5-20 um), between the
calibration's nodes."""
MISMATCH_AXES: dict[str, tuple[float, ...]] = {
    "sensor_gain": (0.5, 0.8, 0.9, 0.95, 1.05, 1.1, 1.25, 2.0),
    "housing_damping_factor": (0.5, 2.0),
    "contact_damping_ratio": (0.05, 0.2),
    "housing_mass_factor": (0.8, 1.2),
    "load_factor": (0.9, 1.1),
    "defect_width_mm": (0.5, 0.65, 1.0, 1.2),
}
"""One axis at a time (the others as assumed): what the rig's truth departs from the assumed
rig in. Factors multiply the assumed value; ``load_factor`` is the true load over the stated."""
MISMATCH_RANGES: dict[str, tuple[float, float, bool]] = {
    "sensor_gain": (0.5, 2.0, True), "housing_damping_factor": (0.5, 2.0, True),
    "contact_damping_ratio": (0.05, 0.2, True), "housing_mass_factor": (0.8, 1.2, False),
    "load_factor": (0.9, 1.1, False), "defect_width_mm": (0.5, 1.2, False)}
"""Ranges of the combined draws (low, high, log-uniform)."""
MISMATCH_COMBINED = 6
"""Draws per condition and clearance with every axis off at once (seeded)."""
NOMINAL_TRUTH: dict[str, float] = {"sensor_gain": 1.0, "housing_damping_factor": 1.0,
                                   "contact_damping_ratio": Structure().contact_damping_ratio,
                                   "housing_mass_factor": 1.0, "load_factor": 1.0,
                                   "defect_width_mm": Operating.defect_width_mm}


@dataclass(frozen=True)
class MismatchCase:
    """One record of the mismatch grid: the truth and what the monitor said."""

    condition: str
    clearance_um: float
    truth: tuple[tuple[str, float], ...]
    group: str
    fault: str
    estimate_um: float
    low_um: float
    high_um: float
    model_fit: float
    width_mm: float

    @property
    def answered(self) -> bool:
        return math.isfinite(self.estimate_um)

    @property
    def true_width_mm(self) -> float:
        return dict(self.truth)["defect_width_mm"]

    @property
    def honest(self) -> bool:
        """No estimate, or the truth inside the interval."""
        return not self.answered or self.low_um <= self.clearance_um <= self.high_um

    @classmethod
    def judged(cls, condition: str, clearance_um: float, truth: Mapping[str, float],
               group: str, report: "HealthReport | None") -> "MismatchCase":
        """A case from the monitor's report (None: not judged, e.g. its baseline refused)."""
        case = (condition, clearance_um, tuple(sorted(truth.items())), group)
        if report is None:
            return cls(*case, "", *(math.nan,) * 5)
        return cls(*case, report.fault, report.clearance_um, report.clearance_um_low,
                   report.clearance_um_high, report.model_fit, report.spall_width_mm)

    def to_dict(self) -> dict[str, object]:
        """The case as JSON values (NaN as None, the truth as a mapping)."""
        return {"condition": self.condition, "clearance_um": self.clearance_um,
                "group": self.group, "truth": dict(self.truth), "fault": self.fault,
                "estimate_um": _finite(self.estimate_um), "low_um": _finite(self.low_um),
                "high_um": _finite(self.high_um), "model_fit": _finite(self.model_fit),
                "width_mm": _finite(self.width_mm)}


def mismatch_truths(combined: int = MISMATCH_COMBINED, seed: int = MISMATCH_SEED
                    ) -> list[tuple[str, dict[str, float]]]:
    """(group, truth) of every mismatch: the nominal rig, each axis value alone, and
    ``combined`` draws with every axis off."""
    out = [("self_consistent", dict(NOMINAL_TRUTH))]
    for axis, values in MISMATCH_AXES.items():
        out += [(axis, {**NOMINAL_TRUTH, axis: v}) for v in values]
    rng = np.random.default_rng(seed)
    for _ in range(combined):
        draw = {}
        for axis, (low, high, log) in MISMATCH_RANGES.items():
            u = rng.uniform()
            draw[axis] = float(low * (high / low) ** u if log else low + (high - low) * u)
        out.append(("combined", draw))
    return out


def _truth_model(bearing: Bearing, condition: str, clearance_um: float,
                 truth: dict[str, float]):
    s = Structure()
    structure = replace(s, housing_damping_ns_per_m=s.housing_damping_ns_per_m
                        * truth["housing_damping_factor"],
                        contact_damping_ratio=truth["contact_damping_ratio"],
                        housing_mass_kg=s.housing_mass_kg * truth["housing_mass_factor"])
    op = Operating(rpm=Operating.rpm, load_n=Operating.load_n * truth["load_factor"],
                   condition=condition, clearance_um=clearance_um,
                   defect_width_mm=truth["defect_width_mm"])
    return make_model(bearing, op, structure)


def run_mismatch(bearing: Bearing, calibrator: Calibrator,
                 clearances_um: Sequence[float] = MISMATCH_CLEARANCE_UM,
                 combined: int = MISMATCH_COMBINED) -> dict[str, object]:
    """The mismatch grid: records of rigs that differ from the assumed one (6206, 1500 rpm,
    1600 N stated, 0.5 m/s^2 noise, 0.8 mm spall, the paper's structure, gain 1), judged by
    :func:`~bearing_ros.analysis.estimator.assess_record` told the assumed values; a record is
    ``gain * acceleration + noise`` (:func:`~bearing_ros.physics.rig.sensor_output`), 2 s after
    0.55 s settling, seeds unlike the calibration's. Every record is judged twice: as it is, and
    relative to a baseline of the same rig (same condition and spall) at
    :data:`BASELINE_CLEARANCE_UM`, known (a baseline the model refuses leaves its records
    without an estimate).
    Reports, over all and per group, without and with the baseline, the share of honest cases
    (no estimate, or the truth inside the 95 % interval), the share answered, MAE and mean
    interval width of the answered, and how far their spall width is off."""
    from ..analysis.estimator import assess_record
    from ..physics.batch import simulate_batch

    t0 = time.perf_counter()
    truths = mismatch_truths(combined)
    # (condition, clearance, index of the truth): the cases, then one baseline per condition and
    # truth, the case's baseline the one with its condition and truth
    plan = [(c, k, n) for c in MISMATCH_CONDITIONS for k in clearances_um
            for n in range(len(truths))]
    bases = [(c, BASELINE_CLEARANCE_UM, n) for c in MISMATCH_CONDITIONS
             for n in range(len(truths))]
    models = [_truth_model(bearing, c, k, truths[n][1]) for c, k, n in plan + bases]
    settle = int(round(GRID_SETTLE_S * FS_HZ))
    clean = simulate_batch(models, GRID_DURATION_S + settle / FS_HZ, FS_HZ,
                           seed=MISMATCH_SEED)[:, 1, settle:]
    rng = noise_generator(MISMATCH_SEED)
    records = [sensor_output(a, truths[n][1]["sensor_gain"], GRID_NOISE_RMS, rng)
               for a, (_, _, n) in zip(clean, plan + bases)]
    simulated_s = time.perf_counter() - t0

    def judge(x: np.ndarray, **kwargs):
        return assess_record(x, FS_HZ, bearing, Operating.rpm, Operating.load_n,
                             noise_rms=GRID_NOISE_RMS, calibrator=calibrator, **kwargs)[1]

    baselines: dict[tuple[str, int], Baseline | None] = {}
    refused = []
    for (condition, clearance, n), x in zip(bases, records[len(plan):]):
        try:
            baselines[condition, n] = judge(x, baseline_clearance_um=clearance).baseline
        except ValueError as exc:
            baselines[condition, n] = None
            refused.append(f"{condition} {truths[n][0]} {truths[n][1]}: {exc}")
    cases: dict[str, list[MismatchCase]] = {"without": [], "with": []}
    for (condition, clearance, n), x in zip(plan, records):
        group, truth = truths[n]
        baseline = baselines[condition, n]
        cases["without"].append(MismatchCase.judged(condition, clearance, truth, group,
                                                    judge(x)))
        cases["with"].append(MismatchCase.judged(condition, clearance, truth, group,
                                                 judge(x, baseline=baseline) if baseline
                                                 else None))
    out: dict[str, object] = {}
    for name, rows in cases.items():
        out[f"groups_{name}_baseline"] = _mismatch_groups(rows)
        out[f"cases_{name}_baseline"] = [c.to_dict() for c in rows]
    out.update({"fault_right": sum(c.fault == c.condition for c in cases["without"])
                / len(plan),
                "baselines_refused": refused, "baseline_clearance_um": BASELINE_CLEARANCE_UM,
                "clearance_um": list(clearances_um), "combined_draws": combined,
                "assumed": {"bearing": bearing.name, "rpm": Operating.rpm,
                            "load_n": Operating.load_n, "noise_rms": GRID_NOISE_RMS,
                            "defect_width_mm": Operating.defect_width_mm},
                "records": len(plan) + len(bases), "simulate_s": simulated_s,
                "wall_s": time.perf_counter() - t0, "load_average_1min": os.getloadavg()[0]})
    return out


def _mismatch_groups(cases: Sequence[MismatchCase]) -> dict[str, dict[str, object]]:
    """:func:`mismatch_summary` over all cases and per group (and the gain within 10 %, and the
    assumed rig per condition)."""
    groups: dict[str, list[MismatchCase]] = {"all": list(cases)}
    for case in cases:
        groups.setdefault(case.group, []).append(case)
        gain = dict(case.truth)["sensor_gain"]
        if case.group == "sensor_gain" and abs(gain - 1.0) <= 0.1 + 1e-9:
            groups.setdefault("gain_within_10pct", []).append(case)
    for condition in MISMATCH_CONDITIONS:
        groups[f"self_consistent_{condition}"] = [
            c for c in groups["self_consistent"] if c.condition == condition]
    return {name: mismatch_summary(rows) for name, rows in groups.items()}


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def mismatch_summary(rows: Sequence[MismatchCase]) -> dict[str, object]:
    """Honest share, answered share, and of the answered: MAE and mean interval width, um, the
    spall width's mean absolute error, mm, and the share of widths within 0.1 mm."""
    answered = [r for r in rows if r.answered]
    out: dict[str, object] = {"cases": len(rows),
                              "honest": sum(r.honest for r in rows) / len(rows),
                              "answered": len(answered) / len(rows)}
    if answered:
        out["mae_um"] = float(np.mean([abs(r.estimate_um - r.clearance_um) for r in answered]))
        out["interval_width_um"] = float(np.mean([r.high_um - r.low_um for r in answered]))
        width_error = [abs(r.width_mm - r.true_width_mm) for r in answered]
        out["spall_mae_mm"] = float(np.mean(width_error))
        out["spall_within_0.1mm"] = float(np.mean([e <= 0.1 + 1e-9 for e in width_error]))
    return out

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

With ``--healthy``: healthy records over the datasets' ranges (:data:`HEALTHY_POINTS`: 900-1800
rpm, 800-3200 N; clearances 0-100 um), judged as in the grid: the share the monitor calls a fault
and the share the lines alone call one (a healthy bearing with clearance shows ball-pass lines
that only the model's varying-compliance check tells from a spall). Records of the model's own
rig: a self-consistency check.

With ``--carry``: rigs off the model, without and with a healthy baseline carried across load,
speed and condition (:mod:`bearing_ros.bench.carry`).
"""

from __future__ import annotations

import math
import os
import statistics
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from ..defaults import CHUNK_S, FS_HZ, HOP_S, WINDOW_S
from ..physics.bearing import Bearing
from ..physics.model import Operating, make_model

if TYPE_CHECKING:
    from ..analysis.calibration import Calibrator

GRID_RPM = (1500.0, 1800.0)
GRID_LOAD_N = (800.0, 1600.0)
GRID_CLEARANCE_UM = tuple(float(c) for c in np.linspace(0.0, 100.0, 9))
"""0, 12.5, ... 100 um: half on the calibration's 5 um nodes, half between them."""
GRID_NOISE_RMS = 0.5
"""Sensor noise of the grid records, m/s^2 (about the healthy bearing's own level)."""
GRID_DURATION_S = 2.0
UPDATE_NOISE_RMS = 1.0
"""Sensor noise of the update bench's record, m/s^2 (the default calibration's)."""
GRID_SETTLE_S = 0.55
GRID_SEED = 777
HEALTHY_POINTS = ((900.0, 800.0), (1100.0, 2400.0), (1350.0, 1600.0), (1800.0, 3200.0))
"""(rpm, load N) of the healthy bench: the corners and the middle of the datasets' ranges."""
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
    line_fault: str = ""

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
                              report.clearance_um_low, report.clearance_um_high,
                              report.line_fault))
    return out


def summarize(results: Sequence[CaseResult]) -> dict[str, object]:
    """Fault accuracy overall; per condition the cases without a clearance, and over those with
    one the clearance MAE, largest error, coverage and mean interval width."""
    from ..analysis.decision import FAULT_CALLS
    normal = [r for r in results if r.condition == "normal"]
    summary: dict[str, object] = {
        "cases": len(results),
        "fault_accuracy": sum(r.fault_right for r in results) / len(results),
        "fault_wrong": [f"{r.condition} {r.clearance_um:g} um {r.rpm:g} rpm {r.load_n:g} N -> "
                        f"{r.fault}" for r in results if not r.fault_right],
        "normal_cases": len(normal),
        "false_alarms": sum(r.fault in FAULT_CALLS for r in normal),
        "line_false_alarms": sum(r.line_fault in FAULT_CALLS for r in normal),
    }
    for condition in BENCH_CONDITIONS:
        every = [r for r in results if r.condition == condition]
        if not every:
            continue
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


def run_healthy(bearing: Bearing, calibrator: Calibrator) -> dict[str, object]:
    """The healthy bench (see the module docstring)."""
    from ..analysis.decision import FAULT_CALLS
    results: list[CaseResult] = []
    t0 = time.perf_counter()
    for rpm, load in HEALTHY_POINTS:
        results += evaluate_point(bearing, calibrator, rpm, load, ("normal",), GRID_CLEARANCE_UM)
    summary = summarize(results)
    summary.update({"bearing": bearing.name, "points_rpm_load_n": [list(p) for p in HEALTHY_POINTS],
                    "clearance_um": list(GRID_CLEARANCE_UM), "noise_rms": GRID_NOISE_RMS,
                    "duration_s": GRID_DURATION_S,
                    "line_false_alarm_cases": [f"{r.clearance_um:g} um {r.rpm:g} rpm "
                                               f"{r.load_n:g} N" for r in results
                                               if r.line_fault in FAULT_CALLS],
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
                 FS_HZ, noise_rms=UPDATE_NOISE_RMS, seed=1)[1]
    monitor = RollingMonitor(FS_HZ, bearing, rpm, load, window_s, hop_s,
                             noise_rms=UPDATE_NOISE_RMS, calibrator=calibrator)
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

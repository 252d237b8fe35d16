"""The fault-call grid at steady and varying speed (``bearing-ros bench-monitor --diagnosis``).

Records of the 6-DOF model (a self-consistency check: the model judges its own records) with
sensor noise, each judged by its fault lines alone
(:func:`~bearing_ros.analysis.diagnostics.analyze`, no clearance model: ``line_fault``):

- **steady**: every condition of :data:`DIAG_CONDITIONS` (ball, outer, inner) at every speed of
  :data:`DIAG_RPM`, load and clearance, :data:`STEADY_DURATION_S` long, judged at the known
  speed as a whole record, and as the monitor's 1 s windows (0.5 s hop).
- **varying speed**: run-ups and coast-downs across a factor 2 (:data:`RAMPS`, 900 <-> 1800 rpm
  over :data:`RAMP_DURATION_S`, after a settling time at the first speed), judged with the
  record's speed channel (over shaft angle), as a whole record and as 1 s windows.

Right means the condition's call (``ball``, ``outer``, ``inner``); for ball records it also
counts the race calls (outer or inner), which must stay rare. Targets (issue 13): ball called
ball in >= 95 % of records, run-ups and coast-downs right in >= 95 %, race calls on ball records
<= 2 %.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..analysis.diagnostics import analyze
from ..analysis.rolling import RollingAnalyzer
from ..defaults import FS_HZ, WINDOW_S
from ..physics.bearing import Bearing
from ..physics.batch import case_seed, simulate_batch
from ..physics.integrator import simulate
from ..physics.model import Operating, make_model
from ..physics.speed import SpeedProfile

DIAG_CONDITIONS = ("ball", "outer", "inner")
DIAG_RPM = (900.0, 1200.0, 1500.0, 1800.0)
DIAG_LOAD_N = (800.0, 1600.0, 2400.0)
DIAG_CLEARANCE_UM = (0.0, 10.0, 20.0, 30.0, 40.0, 60.0)
DIAG_NOISE_RMS = 1.0
"""Sensor noise of every record, m/s^2."""
STEADY_DURATION_S = 2.0
RAMP_DURATION_S = 4.0
RAMPS = ((900.0, 1800.0), (1800.0, 900.0))
"""(from, to) rpm of the run-ups and coast-downs: a factor 2 over :data:`RAMP_DURATION_S`."""
SETTLE_S = 0.55
SEED = 1313
DIAG_HOP_S = 0.5
"""Hop of the 1 s windows judged, s: twice the monitor's, half as many windows to judge."""
RACES = ("outer", "inner")


@dataclass(frozen=True)
class Judged:
    """One record: what it is and what was called."""

    kind: str            # "steady" or "ramp"
    condition: str
    rpm: tuple[float, float]
    load_n: float
    clearance_um: float
    fault: str           # the whole record's call
    windows: tuple[str, ...]  # the calls of its 1 s windows

    @property
    def right(self) -> bool:
        return self.fault == self.condition


def _judge(kind: str, condition: str, rpm: tuple[float, float], load_n: float,
           clearance_um: float, x: np.ndarray, bearing: Bearing,
           speed_rpm: np.ndarray | None) -> Judged:
    shaft = None if speed_rpm is None else speed_rpm / 60.0
    nominal = 0.5 * (rpm[0] + rpm[1])
    whole = analyze(x, FS_HZ, bearing, nominal, shaft_hz=shaft)
    analyzer = RollingAnalyzer(FS_HZ, bearing, nominal, window_s=WINDOW_S, hop_s=DIAG_HOP_S)
    windows = analyzer.push(x, shaft_hz=shaft)
    return Judged(kind, condition, rpm, load_n, clearance_um, whole.decision.fault,
                  tuple(a.decision.fault for a in windows))


def steady_cases(bearing: Bearing, conditions: Sequence[str] = DIAG_CONDITIONS,
                 rpms: Sequence[float] = DIAG_RPM, loads: Sequence[float] = DIAG_LOAD_N,
                 clearances: Sequence[float] = DIAG_CLEARANCE_UM) -> list[Judged]:
    """Every steady-speed record, simulated in one batch and judged."""
    cases = [(c, r, w, k) for c in conditions for r in rpms for w in loads for k in clearances]
    models = [make_model(bearing, Operating(rpm=r, load_n=w, condition=c, clearance_um=k))
              for c, r, w, k in cases]
    settle = int(round(SETTLE_S * FS_HZ))
    records = simulate_batch(models, STEADY_DURATION_S + settle / FS_HZ, FS_HZ,
                             noise_rms=DIAG_NOISE_RMS, seed=SEED)[:, 1, settle:]
    return [_judge("steady", c, (r, r), w, k, x, bearing, None)
            for (c, r, w, k), x in zip(cases, records)]


def ramp_cases(bearing: Bearing, conditions: Sequence[str] = DIAG_CONDITIONS,
               ramps: Sequence[tuple[float, float]] = RAMPS,
               loads: Sequence[float] = DIAG_LOAD_N,
               clearances: Sequence[float] = DIAG_CLEARANCE_UM) -> list[Judged]:
    """Every run-up and coast-down, simulated one by one (a speed profile each) and judged with
    its speed channel."""
    out = []
    cases = [(c, p, w, k) for c in conditions for p in ramps for w in loads for k in clearances]
    settle = int(round(SETTLE_S * FS_HZ))
    for index, (c, (r0, r1), w, k) in enumerate(cases):
        profile = SpeedProfile((0.0, SETTLE_S, SETTLE_S + RAMP_DURATION_S), (r0, r0, r1))
        model = make_model(bearing, Operating(rpm=r1, load_n=w, condition=c, clearance_um=k))
        x = simulate(model, RAMP_DURATION_S, FS_HZ, settle_s=SETTLE_S, noise_rms=DIAG_NOISE_RMS,
                     seed=case_seed(SEED + 1, index), rpm_profile=profile)[1]
        speed = profile.rpm_at((settle + np.arange(x.size)) / FS_HZ)
        out.append(_judge("ramp", c, (r0, r1), w, k, x, bearing, speed))
    return out


def share(count: int, total: int) -> float:
    return count / total if total else float("nan")


def summarize(results: Sequence[Judged]) -> dict[str, object]:
    """Per kind (steady, ramp) and condition: records, calls right, race calls on ball records,
    and the same over the 1 s windows; the wrong calls listed."""
    summary: dict[str, object] = {}
    for kind in ("steady", "ramp"):
        rows = [r for r in results if r.kind == kind]
        if not rows:
            continue
        for condition in sorted({r.condition for r in rows}):
            sel = [r for r in rows if r.condition == condition]
            windows = [w for r in sel for w in r.windows]
            key = f"{kind}_{condition}"
            summary[f"{key}_records"] = len(sel)
            summary[f"{key}_right"] = share(sum(r.right for r in sel), len(sel))
            summary[f"{key}_windows_right"] = share(windows.count(condition), len(windows))
            if condition == "ball":
                summary[f"{key}_race_calls"] = share(sum(r.fault in RACES for r in sel),
                                                     len(sel))
                summary[f"{key}_windows_race_calls"] = share(
                    sum(w in RACES for w in windows), len(windows))
        summary[f"{kind}_right"] = share(sum(r.right for r in rows), len(rows))
    summary["wrong"] = [f"{r.kind} {r.condition} {r.rpm[0]:g}->{r.rpm[1]:g} rpm {r.load_n:g} N "
                        f"{r.clearance_um:g} um -> {r.fault}" for r in results if not r.right]
    return summary


def run_diagnosis_grid(bearing: Bearing) -> dict[str, object]:
    """The whole grid: steady then varying speed, with wall time and machine load."""
    t0 = time.perf_counter()
    results = steady_cases(bearing)
    steady_s = time.perf_counter() - t0
    results += ramp_cases(bearing)
    summary = summarize(results)
    summary.update({"bearing": bearing.name, "rpm": list(DIAG_RPM), "ramps_rpm": list(RAMPS),
                    "load_n": list(DIAG_LOAD_N), "clearance_um": list(DIAG_CLEARANCE_UM),
                    "noise_rms": DIAG_NOISE_RMS, "steady_duration_s": STEADY_DURATION_S,
                    "ramp_duration_s": RAMP_DURATION_S, "steady_wall_s": steady_s,
                    "wall_s": time.perf_counter() - t0,
                    "load_average_1min": os.getloadavg()[0]})
    return summary


def table(summary: dict[str, object]) -> str:
    """The grid as a Markdown table (shares in %)."""
    lines = ["| speed | condition | records | called right | 1 s windows right | race calls "
             "(ball records / windows) |", "|---|---|---|---|---|---|"]
    for kind, label in (("steady", "steady 900-1800 rpm"), ("ramp", "900 <-> 1800 rpm in 4 s")):
        for condition in DIAG_CONDITIONS:
            key = f"{kind}_{condition}"
            if f"{key}_records" not in summary:
                continue
            race = (f"{100 * summary[f'{key}_race_calls']:.1f} % / "
                    f"{100 * summary[f'{key}_windows_race_calls']:.1f} %"
                    if condition == "ball" else "")
            lines.append(f"| {label} | {condition} | {summary[f'{key}_records']} | "
                         f"{100 * summary[f'{key}_right']:.1f} % | "
                         f"{100 * summary[f'{key}_windows_right']:.1f} % | {race} |")
    return "\n".join(lines)

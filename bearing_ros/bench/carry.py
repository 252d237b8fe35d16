"""The carry bench (issue 22, ``bearing-ros bench-monitor --carry``): does the clearance estimate
stay honest on rigs off the model, and does a healthy baseline carry across load, speed and
condition?

**Test rigs**: :data:`TEST_RIGS` draws from the issue's grid (gain x0.5-2, housing and contact
damping x0.5-2, housing mass +/-20 %, stated load off by +/-10 %, spall 0.5-1.2 mm; every
quantity drawn, so several are off at once in every draw; seed :data:`RIG_SEED`, not the bank's
draws). **Without a baseline**: each rig at every point of :data:`POINTS` (800-3200 N, 900-1800
rpm, on and between the surface's nodes) x normal, outer, inner, at a clearance drawn in 2-110
um, plus the issue's case (healthy, 45 um, 2000 N, 1500 rpm). **With a baseline**: a healthy
record of each rig at :data:`BASELINE_UM` and the baseline's point, then records of the same rig
at loads x0.6-1.5, speeds x0.6-1.2 and conditions outer, inner, ball (:data:`CARRY_POINTS`).

Every record is ``gain x acceleration + noise`` (:data:`NOISE_RMS`), :data:`RECORD_S` long after
:data:`SETTLE_S`, with integrator and noise seeds unlike the bank's, judged by
:func:`~bearing_ros.analysis.estimator.assess_record` at the stated load and speed (the fault
call included: a wrong call is judged on the wrong condition's bank). *Honest*: no estimate, or
the truth inside the interval; *answered*: an estimate given; MAE and interval width over the
answered.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..analysis.decision import RIGHT_CALL
from ..physics.bearing import Bearing
from ..physics.model import Operating, Structure, make_model

TEST_RIGS = 16
RIG_SEED = 2222
NOISE_RMS = 1.0
RECORD_S = 4.0
SETTLE_S = 0.4
FS = 25600.0
CHUNK = 32
POINTS: tuple[tuple[float, float], ...] = (
    (1500.0, 1600.0), (1250.0, 1000.0), (1550.0, 2400.0), (950.0, 1300.0), (1800.0, 3200.0),
    (900.0, 800.0))
"""(rpm, stated load N) of the grid without a baseline: nodes and points between them."""
CONDITIONS = ("normal", "outer", "inner")
ISSUE_CASE = (1500.0, 2000.0, "normal", 45.0)
BASELINE_POINT = (1500.0, 1600.0)
BASELINE_UM = 20.0
CARRY_POINTS: tuple[tuple[float, float], ...] = (
    (1500.0, 960.0), (1500.0, 2400.0), (900.0, 1600.0), (1800.0, 1600.0), (1200.0, 1300.0),
    (1650.0, 2100.0))
"""(rpm, load) the baseline is carried to: loads x0.6-1.5, speeds x0.6-1.2 of its point."""
CARRY_CONDITIONS = ("outer", "inner", "ball")


def test_rigs(count: int = TEST_RIGS, seed: int = RIG_SEED) -> list[dict[str, float]]:
    """The test rigs: each a value of every :data:`~bearing_ros.analysis.calibration.PRIOR`
    coordinate (factors, or values for the absolute ones)."""
    from ..analysis.calibration import PRIOR

    rng = np.random.default_rng(seed)
    return [{c.name: c.draw(rng.uniform()) for c in PRIOR} for _ in range(count)]


def rig_model(bearing: Bearing, rig: dict[str, float], rpm: float, load_n: float,
              condition: str, clearance_um: float):
    """The model and sensor gain of a test rig at a stated point."""
    from ..analysis.calibration import PRIOR
    from ..analysis.calibration.prior import apply_draw

    op = Operating(rpm=rpm, load_n=load_n, condition=condition, clearance_um=clearance_um)
    op, structure, gain = apply_draw(PRIOR, np.array([rig[c.name] for c in PRIOR]), op,
                                     Structure())
    return make_model(bearing, op, structure), gain


@dataclass(frozen=True)
class Case:
    """One record: the truth and what the monitor said."""

    group: str
    rig: int
    rpm: float
    load_n: float
    condition: str
    clearance_um: float
    fault: str = ""
    estimate_um: float = math.nan
    low_um: float = math.nan
    high_um: float = math.nan

    @property
    def honest(self) -> bool:
        return not math.isfinite(self.estimate_um) or self.low_um <= self.clearance_um \
            <= self.high_um


def simulate_cases(bearing: Bearing, rigs: Sequence[dict[str, float]], cases: Sequence[Case],
                   seed: int) -> np.ndarray:
    """The Y records (n, samples) of ``cases``, float32: batches of :data:`CHUNK` records,
    integrator seeds ``seed + i``, noise seeds ``seed + 7919 i``."""
    from ..physics.batch import simulate_batch
    from ..physics.rig import noise_generator, sensor_output

    models = [rig_model(bearing, rigs[c.rig], c.rpm, c.load_n, c.condition, c.clearance_um)
              for c in cases]
    out = np.empty((len(cases), int(round(RECORD_S * FS))), dtype=np.float32)
    for lo in range(0, len(models), CHUNK):
        part = models[lo:lo + CHUNK]
        acc = simulate_batch([m for m, _ in part], RECORD_S, FS, settle_s=SETTLE_S,
                             seed=seed + lo)[:, 1]
        for j, (a, (_, g)) in enumerate(zip(acc, part)):
            out[lo + j] = sensor_output(a, g, NOISE_RMS, noise_generator(seed + 7919 * (lo + j)))
    return out


def judge(bearing: Bearing, calibrator, case: Case, x: np.ndarray, baseline=None) -> Case:
    from ..analysis.estimator import assess_record

    _, r = assess_record(x.astype(float), FS, bearing, case.rpm, case.load_n,
                         noise_rms=NOISE_RMS,
                         calibrator=calibrator, baseline=baseline)
    return replace(case, fault=r.fault, estimate_um=r.clearance_um, low_um=r.clearance_um_low,
                   high_um=r.clearance_um_high)


def summary(cases: Sequence[Case]) -> dict[str, float]:
    """Honest and answered shares, MAE and mean interval width of the answered, fault right."""
    if not cases:
        return {"cases": 0}
    answered = [c for c in cases if math.isfinite(c.estimate_um)]
    out = {"cases": len(cases), "honest": float(np.mean([c.honest for c in cases])),
           "answered": len(answered) / len(cases),
           "fault_right": float(np.mean([c.fault == RIGHT_CALL[c.condition] for c in cases]))}
    if answered:
        out["mae_um"] = float(np.mean([abs(c.estimate_um - c.clearance_um) for c in answered]))
        out["interval_um"] = float(np.mean([c.high_um - c.low_um for c in answered]))
    return out


def run_carry(bearing: Bearing, calibrator, rigs: int = TEST_RIGS) -> dict[str, object]:
    """The whole bench (module docstring): summaries without and with the baseline, per group,
    and the cases."""
    from ..analysis.calibration import OperatingPoint, record_windows
    from ..analysis.estimator import assess_record, fit_baseline

    t0, cpu0 = time.perf_counter(), time.process_time()
    test = test_rigs(rigs)
    rng = np.random.default_rng(RIG_SEED + 1)
    plain = [Case(f"{rpm:g}rpm_{load:g}N_{cond}", i, rpm, load, cond,
                  float(np.round(rng.uniform(2.0, 110.0), 1)))
             for rpm, load in POINTS for cond in CONDITIONS for i in range(len(test))]
    plain += [Case("issue_45um_2000N", i, *ISSUE_CASE) for i in range(len(test))]
    base_cases = [Case("baseline", i, *BASELINE_POINT, "normal", BASELINE_UM)
                  for i in range(len(test))]
    carried = [Case(f"carry_{rpm:g}rpm_{load:g}N_{cond}", i, rpm, load, cond,
                    float(np.round(rng.uniform(2.0, 110.0), 1)))
               for rpm, load in CARRY_POINTS for cond in CARRY_CONDITIONS
               for i in range(len(test))]
    x_plain = simulate_cases(bearing, test, plain, 310000)
    x_base = simulate_cases(bearing, test, base_cases, 320000)
    x_carry = simulate_cases(bearing, test, carried, 330000)
    sim_s = time.perf_counter() - t0
    without = [judge(bearing, calibrator, c, x) for c, x in zip(plain, x_plain)]
    baselines, refused = [], []
    for c, x in zip(base_cases, x_base):
        x = x.astype(float)
        _, r = assess_record(x, FS, bearing, c.rpm, c.load_n, noise_rms=NOISE_RMS,
                             calibrator=calibrator)
        point = OperatingPoint(bearing, c.rpm, c.load_n, FS, noise_rms=NOISE_RMS)
        w = record_windows(x, FS, point.window_s, point.config)
        try:
            baselines.append(fit_baseline(r, w.mean(axis=0), point, calibrator, BASELINE_UM,
                                          0.0, len(w)))
        except ValueError as exc:
            baselines.append(None)
            refused.append(f"rig {c.rig}: {exc}")
    with_ = [judge(bearing, calibrator, c, x, baselines[c.rig])
             for c, x in zip(carried, x_carry)]
    no_base_carry = [judge(bearing, calibrator, c, x) for c, x in zip(carried, x_carry)]
    out: dict[str, object] = {
        "without_baseline": summary([c for c in without if c.group != "issue_45um_2000N"]),
        "issue_case": summary([c for c in without if c.group == "issue_45um_2000N"]),
        "with_baseline": summary(with_),
        "with_baseline_race": summary([c for c in with_ if c.condition != "ball"]),
        "carry_points_without_baseline": summary(no_base_carry),
        "baseline_ess": [round(b.ess, 2) if b else None for b in baselines],
        "baselines_refused": refused,
        "groups_without": {g: summary([c for c in without if c.group == g])
                           for g in dict.fromkeys(c.group for c in without)},
        "groups_with": {g: summary([c for c in with_ if c.group == g])
                        for g in dict.fromkeys(c.group for c in with_)},
        "rigs": len(test), "record_s": RECORD_S, "noise_rms": NOISE_RMS,
        "simulate_s": sim_s, "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - cpu0, "load_average_1min": os.getloadavg()[0],
        "cases_without": [c.__dict__ for c in without],
        "cases_with": [c.__dict__ for c in with_],
    }
    return out

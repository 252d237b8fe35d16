"""Speed and accuracy of the compiled integrator, measured in one run (``bearing-ros bench``).

At 1500 rpm, 1600 N, 20 um, fs 25.6 kHz (the :class:`~bearing_ros.physics.model.Operating`
defaults and the integrator's default rate), for every condition (normal, outer, inner, ball):

- ``rtf_<condition>``: single-stream real-time factor (simulated s per wall s, one core), best
  of ``REPEATS`` runs of ``RTF_DURATION_S`` after a warm-up;
- ``rtf_ramp``: the same at varying speed: the outer-race case run up along ``RAMP_PROFILE``
  (a factor 2 in speed over the run, every fine step at its own speed);
- ``error_<condition>``: relative RMS of X_r'' against the reference solver
  (:func:`~bearing_ros.physics.reference.solve_reference`, DOP853, rtol 1e-10) over
  ``ERROR_DURATION_S``; the reference's fine-grid acceleration goes through the same decimation
  filter (:func:`~bearing_ros.physics.decimation.decimate_from_start`);
- ``scipy_rtf``: real-time factor of ``solve_ivp`` LSODA (rtol 1e-6, atol 1e-12 m; the plain
  NumPy right-hand side of :mod:`bearing_ros.physics.reference`) on the same models, total
  simulated over total wall time, ``SCIPY_DURATION_S`` each; ``scipy_error``: its error as above;
- ``speedup_vs_scipy``: our total simulated over total wall time for those, over scipy_rtf;
- ``batch_sim_s_per_s``: :func:`~bearing_ros.physics.batch.simulate_batch` throughput on all cores
  (``BATCH_CASES`` cases: the conditions in turn at clearances 5-40 um, ``BATCH_DURATION_S`` each,
  model set-up included), best of ``BATCH_REPEATS`` after a short warm-up batch;
- ``startup_s``: wall time from launching a fresh Python process to its first 0.1 s chunk
  (warm JIT cache);
- with a rig (``bench --structure-file``, :class:`~bearing_ros.physics.rig.Realism`):
  ``rtf_rig_<condition>``, the single-stream real-time factor with the rig's sources and chain,
  and ``rig_rtf_ratio_<condition>``, it over the plain model's, both in CPU time
  (``time.process_time``, steadier than wall time on a shared machine), each the best of
  ``REPEATS`` runs, plain and rig in turn.

Timings share the machine with whatever else runs on it.
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import TYPE_CHECKING

import numpy as np

from ..defaults import CHUNK_S, FS_HZ
from ..physics.model import CONDITIONS, Operating, make_model

if TYPE_CHECKING:
    from ..physics.rig import Realism, Rig

RTF_DURATION_S = 1.0
REPEATS = 3
RAMP_PROFILE = "0:900,1:1800"
"""Speed of ``rtf_ramp``: s:rpm knots over ``RTF_DURATION_S``."""
ERROR_DURATION_S = 0.1
SCIPY_DURATION_S = 0.02
SCIPY_RTOL, SCIPY_ATOL = 1e-6, 1e-12
BATCH_CASES = 64
BATCH_DURATION_S = 1.0
BATCH_REPEATS = 2
FIRST_CHUNK = ("import time, sys; t0 = float(sys.argv[1]);"
               "from bearing_ros.physics.integrator import StreamingSimulator;"
               "from bearing_ros.physics.model import make_model;"
               f"StreamingSimulator(make_model()).next({round(FS_HZ * CHUNK_S)});"
               "print(time.time() - t0)")


def _relative_rms_error(model_condition: str, accel_x: np.ndarray, reference_x: np.ndarray
                        ) -> float:
    n = min(accel_x.size, reference_x.size)
    if n == 0:
        raise ValueError(f"no overlap to compare for {model_condition}")
    diff = accel_x[:n] - reference_x[:n]
    return float(np.sqrt(np.mean(diff**2) / np.mean(reference_x[:n] ** 2)))


def rig_figures(models: dict, realism: Realism, sensor_gain: float = 1.0
                ) -> dict[str, float]:
    """``rtf_rig_<condition>`` and ``rig_rtf_ratio_<condition>`` (module docstring)."""
    from ..physics.integrator import StreamingSimulator

    n = int(round(RTF_DURATION_S * FS_HZ))
    StreamingSimulator(models["outer"], FS_HZ, realism=realism,
                       sensor_gain=sensor_gain).next(256)  # load the rig variant
    result: dict[str, float] = {}
    for condition, model in models.items():
        best = {False: np.inf, True: np.inf}
        for _ in range(REPEATS):
            for rig in (False, True):
                sim = StreamingSimulator(model, FS_HZ, realism=realism if rig else None,
                                         sensor_gain=sensor_gain)
                start = time.process_time()
                sim.next(n)
                best[rig] = min(best[rig], time.process_time() - start)
        result[f"rtf_rig_{condition}"] = RTF_DURATION_S / best[True]
        result[f"rig_rtf_ratio_{condition}"] = best[False] / best[True]
    return result


def measure(rig: Rig | None = None) -> dict[str, float]:
    """Every figure of the benchmark, measured now (with ``rig``: its figures too)."""
    # numba and scipy.integrate load here, not at import (every command imports this for --help).
    from ..physics.batch import simulate_batch
    from ..physics.decimation import decimate_from_start, oversample_for
    from ..physics.integrator import StreamingSimulator, simulate
    from ..physics.reference import solve_reference
    from ..physics.speed import SpeedProfile

    fine_rate = FS_HZ * oversample_for(FS_HZ)
    models = {c: make_model(operating=Operating(condition=c)) for c in CONDITIONS}
    StreamingSimulator(models["outer"], FS_HZ).next(256)  # load the JIT cache
    result: dict[str, float] = {}
    ours_wall = 0.0
    for condition, model in models.items():
        n = int(round(RTF_DURATION_S * FS_HZ))
        best = np.inf
        for _ in range(REPEATS):
            sim = StreamingSimulator(model, FS_HZ)
            start = time.perf_counter()
            sim.next(n)
            best = min(best, time.perf_counter() - start)
        result[f"rtf_{condition}"] = RTF_DURATION_S / best
        ours_wall += best
        ref = solve_reference(model, ERROR_DURATION_S, fine_rate)
        ref_x = decimate_from_start(ref.accel, oversample_for(FS_HZ))[0]
        result[f"error_{condition}"] = _relative_rms_error(
            condition, simulate(model, ERROR_DURATION_S, FS_HZ)[0], ref_x)
    ramp = SpeedProfile.parse(RAMP_PROFILE)
    ramp_model = make_model(operating=Operating(condition="outer", rpm=ramp.rpm[-1]))
    best = np.inf
    for _ in range(REPEATS):
        sim = StreamingSimulator(ramp_model, FS_HZ, rpm_profile=ramp)
        start = time.perf_counter()
        sim.next(int(round(RTF_DURATION_S * FS_HZ)))
        best = min(best, time.perf_counter() - start)
    result["rtf_ramp"] = RTF_DURATION_S / best
    scipy_wall = 0.0
    scipy_errors = []
    for condition, model in models.items():
        start = time.perf_counter()
        lsoda = solve_reference(model, SCIPY_DURATION_S, fine_rate, method="LSODA",
                                rtol=SCIPY_RTOL, atol=SCIPY_ATOL)
        scipy_wall += time.perf_counter() - start
        ref = solve_reference(model, SCIPY_DURATION_S, fine_rate)
        scipy_errors.append(_relative_rms_error(
            condition, decimate_from_start(lsoda.accel, oversample_for(FS_HZ))[0],
            decimate_from_start(ref.accel, oversample_for(FS_HZ))[0]))
    result["scipy_rtf"] = len(models) * SCIPY_DURATION_S / scipy_wall
    result["scipy_error"] = max(scipy_errors)
    result["speedup_vs_scipy"] = len(models) * RTF_DURATION_S / ours_wall / result["scipy_rtf"]
    clearances = np.linspace(5.0, 40.0, BATCH_CASES // len(CONDITIONS) + 1)
    cases = [make_model(operating=Operating(condition=CONDITIONS[k % len(CONDITIONS)],
                                            clearance_um=float(clearances[k // len(CONDITIONS)])))
             for k in range(BATCH_CASES)]
    simulate_batch(cases, 0.05, FS_HZ)  # load the kernels, start the threads, touch the memory
    best = np.inf
    for _ in range(BATCH_REPEATS):
        start = time.perf_counter()
        simulate_batch(cases, BATCH_DURATION_S, FS_HZ)
        best = min(best, time.perf_counter() - start)
    result["batch_sim_s_per_s"] = BATCH_CASES * BATCH_DURATION_S / best
    out = subprocess.run([sys.executable, "-c", FIRST_CHUNK, repr(time.time())],
                         capture_output=True, text=True, check=True)
    result["startup_s"] = float(out.stdout.strip().splitlines()[-1])
    if rig is not None:
        result.update(rig_figures(models, rig.realism, rig.sensor_gain))
    return result

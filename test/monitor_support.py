"""Shared helpers of the monitor tests: one small calibration and cached simulated records.

The curves of the default settings take minutes to simulate; these tests use a coarser grid
(10 um steps, three windows per clearance), made once per test session and kept in memory only
(nothing is written to the user's cache).
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from bearing_ros.analysis.calibration import CalibrationSettings, Calibrator
from bearing_ros.physics.model import Operating, make_model

FS = 25600.0
RPM, LOAD_N = Operating.rpm, Operating.load_n
NOISE_RMS = 0.5
SETTINGS = CalibrationSettings(clearances_um=tuple(float(c) for c in range(0, 121, 10)),
                               windows=3, seed=4242,
                               width_offsets_mm=(-0.4, -0.2, -0.1, 0.0, 0.1, 0.2, 0.4))


@functools.lru_cache(maxsize=1)
def small_calibrator() -> Calibrator:
    return Calibrator(SETTINGS)


STATED_WIDTH = replace(SETTINGS, width_offsets_mm=(0.0,))
"""The small grid with the stated spall width only: for a test that calibrates an operating point
no other test uses and asks only for the fault call or whether any clearance fits (every width
searched is a curve more to simulate: 7 s of CPU of the 20 s such a point costs)."""


@functools.lru_cache(maxsize=1)
def stated_width_calibrator() -> Calibrator:
    return Calibrator(STATED_WIDTH)


@functools.lru_cache(maxsize=None)
def simulated(condition: str, clearance_um: float, duration_s: float = 2.0,
              seed: int = 99) -> np.ndarray:
    """Y_r'' of a record (m/s^2) after 0.6 s of settling, noise seed unlike the calibration's."""
    from bearing_ros.physics.integrator import simulate

    model = make_model("6206", Operating(condition=condition, clearance_um=clearance_um))
    return simulate(model, duration_s + 0.6, FS, noise_rms=NOISE_RMS, seed=seed)[1, int(0.6 * FS):]

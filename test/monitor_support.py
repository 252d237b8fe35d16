"""Shared helpers of the monitor tests: the calibrations and cached simulated records.

Records at the default calibration's sensor (25.6 kHz, noise 1 m/s^2, the paper's rig) are
judged by :data:`COARSE` banks (:func:`coarse_calibrator`: 8 draws, 20 um nodes), simulated once
per point and condition in the test session's cache (``$BEARING_ROS_CACHE``, a session temp
directory shared by the pytest-xdist workers, never the user's): what the chain does with a
bank. What the default settings' 32 draws give (honesty over the rig prior, the spall width, a
baseline's weights) is checked by the slow tests that take :func:`default_calibrator` (each of
its banks costs about 16 s of a core, 8 times a coarse one's).
"""

from __future__ import annotations

import functools
import numpy as np

from bearing_ros.analysis.calibration import CalibrationSettings, Calibrator
from bearing_ros.analysis.calibration.store import open_store
from bearing_ros.physics.model import Operating, make_model

FS = 25600.0
RPM, LOAD_N = Operating.rpm, Operating.load_n
NOISE_RMS = 1.0
"""The default calibration's sensor noise, m/s^2."""
COARSE = CalibrationSettings(clearances_um=tuple(float(c) for c in range(0, 141, 20)), draws=8)
"""A coarse bank: 8 draws x 8 clearances (about 1/8 of the default's cost)."""


@functools.lru_cache(maxsize=1)
def coarse_calibrator() -> Calibrator:
    """:data:`COARSE` banks, kept in the session's cache (see the module docstring)."""
    return Calibrator(COARSE, store=open_store(""))


@functools.lru_cache(maxsize=1)
def default_calibrator() -> Calibrator:
    """The default settings (a user's monitor's), banks kept in the session's cache: for the
    slow tests of what they give (see the module docstring)."""
    return Calibrator(store=open_store(""))


@functools.lru_cache(maxsize=1)
def coarse_surface_calibrator() -> Calibrator:
    """:data:`COARSE` banks at the default speed x the default load and twice it, normal, outer
    and inner, as a surface (assembled without Dask): a load between the two is judged without
    simulating."""
    from dataclasses import replace

    from bearing_ros.analysis.calibration import OperatingPoint, Surface
    from bearing_ros.analysis.calibration.build import surface_meta
    from bearing_ros.physics.bearing import get_bearing

    point = OperatingPoint(get_bearing("6206"), RPM, LOAD_N, FS, noise_rms=NOISE_RMS)
    loads, conditions = (LOAD_N, 2 * LOAD_N), ("normal", "outer", "inner")
    maker = coarse_calibrator()
    banks = {(0, j, q): maker.bank(replace(point, load_n=load), condition)
             for j, load in enumerate(loads) for q, condition in enumerate(conditions)}
    surface = Surface.from_banks([RPM], loads, conditions, banks,
                                 COARSE.rig_draws(point.structure),
                                 surface_meta(point, COARSE, [RPM], loads, conditions))
    return Calibrator(COARSE, surface=surface)


@functools.lru_cache(maxsize=None)
def simulated(condition: str, clearance_um: float, duration_s: float = 2.0,
              seed: int = 99) -> np.ndarray:
    """Y_r'' of a record (m/s^2) after 0.6 s of settling, noise seed unlike the calibration's."""
    from bearing_ros.physics.integrator import simulate

    model = make_model("6206", Operating(condition=condition, clearance_um=clearance_um))
    return simulate(model, duration_s + 0.6, FS, noise_rms=NOISE_RMS, seed=seed)[1, int(0.6 * FS):]

"""Calibration windows simulated with the model, and the indicators of a window or record.

:func:`simulate_windows` runs the batch integrator over the settings' clearances and turns every
window into its indicator vector; :func:`make_curve` adds the nuisances' stepped runs and makes
the :class:`~.curve.Curve`; :func:`window_indicators` and :func:`record_indicators` are the
indicators of a rig's window or record as the calibration sees them.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ...physics.model import make_model
from ..diagnostics_config import DiagnosticsConfig
from ..indicators import Moments, indicators
from ..spectra import amplitude_spectrum
from .curve import Curve, indicator_vector
from .settings import CLEARANCE_INDICATORS, CalibrationSettings, OperatingPoint

NUISANCE_WINDOWS = 2
"""Windows of a stepped run (the first ones of the nominal run, same noise)."""


def simulate_windows(point: OperatingPoint, condition: str, settings: CalibrationSettings,
                     windows: int | None = None,
                     progress: Callable[[float], None] | None = None) -> np.ndarray:
    """Indicator vectors (clearances, windows, k) from one batch simulation (``windows``:
    default the settings'; ``progress``: called with the fraction simulated, 0-1, as
    :func:`~bearing_ros.physics.batch.simulate_batch` calls it)."""
    from ...physics.batch import simulate_batch

    windows = settings.windows if windows is None else windows
    models = [make_model(point.bearing, point.operating(condition, c), point.structure)
              for c in settings.clearances_um]
    duration = point.window_s * windows
    signals = simulate_batch(models, duration, point.fs_hz, settle_s=settings.settle_s,
                             noise_rms=point.noise_rms, seed=settings.seed,
                             progress=progress)[:, point.channel]
    n_win = int(round(point.window_s * point.fs_hz))
    out = np.empty((len(models), windows, len(CLEARANCE_INDICATORS)))
    for i, x in enumerate(signals):
        for j in range(windows):
            out[i, j] = indicator_vector(window_indicators(x[j * n_win: (j + 1) * n_win],
                                                           point.fs_hz, point.config))
    return out


RunProgress = Callable[[int, int, float], None]
"""Called as a curve is simulated: (runs done, runs in all, fraction of the run under way)."""


def make_curve(point: OperatingPoint, condition: str, settings: CalibrationSettings,
               progress: RunProgress | None = None) -> Curve:
    """Simulate a curve: the nominal runs, then one stepped run per nuisance (see the package
    docstring); ``progress`` is told how far it is (:data:`RunProgress`) after every block the
    integrator runs."""
    steps = [(n, up, n.stepped(point, up)) for n in settings.nuisances for up in (True, False)]
    steps = [(n, up, stepped) for n, up, stepped in steps if stepped != point]

    def run(index: int) -> Callable[[float], None] | None:
        return None if progress is None else \
            (lambda fraction: progress(index, 1 + len(steps), fraction))

    windows = simulate_windows(point, condition, settings, progress=run(0))
    head = min(NUISANCE_WINDOWS, settings.windows)
    base = windows[:, :head].mean(axis=1)
    columns, names = [], []
    for index, (n, up, stepped) in enumerate(steps, 1):
        columns.append((simulate_windows(stepped, condition, settings, head, run(index))
                        .mean(axis=1) - base) / n.sigmas)
        names.append(f"{n.name}{'+' if up else '-'}")
    jac = np.stack(columns, axis=2) if columns else None
    return Curve.from_windows(condition, settings.clearances_um, windows, settings.fine_step_um,
                              jac, tuple(names), math.nan if settings.gain_prior is None
                              else math.log1p(settings.gain_prior) / 2)


def window_indicators(x: np.ndarray, fs_hz: float,
                      config: DiagnosticsConfig) -> dict[str, float]:
    """The indicators of one window, as :func:`~bearing_ros.analysis.diagnostics.analyze`
    computes them."""
    return indicators(Moments.of(x), amplitude_spectrum(x, fs_hz, config.segment_s),
                      config.centroid_band_hz)


def record_indicators(x: np.ndarray, fs_hz: float, window_s: float,
                      config: DiagnosticsConfig) -> dict[str, float]:
    """Indicators of a record as the calibration sees them: the mean over back-to-back windows
    of ``window_s`` (``rms`` averaged as its logarithm)."""
    n = int(round(window_s * fs_hz))
    vectors = np.array([indicator_vector(window_indicators(x[i:i + n], fs_hz, config))
                        for i in range(0, x.size - n + 1, n)])
    mean = vectors.mean(axis=0)
    out = dict(zip(CLEARANCE_INDICATORS, (float(v) for v in mean)))
    out["rms"] = math.exp(mean[0])
    return out

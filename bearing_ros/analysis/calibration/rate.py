"""A stream faster than the surface: its windows judged at the surface's sample rate.

A surface holds the indicators of records at one sample rate and sensor noise; the indicators
depend on both. A stream sampled faster (``param set fs_hz 48000``) would need a calibration of
its own (a minute or more per condition, the monitor blind meanwhile). Instead its clearance
window is resampled to the surface's rate (:func:`scipy.signal.resample_poly`, whose anti-alias
filter keeps the band below the surface's Nyquist frequency) and white noise is added so that the
noise in that band is the surface's: the stream's white noise of RMS ``n`` at rate ``fs`` keeps
``n^2 fs_s / fs`` of its power below ``fs_s / 2``, and the top-up brings it to the surface's
``n_s^2``. This holds when the stream's noise is white and no louder in band than the surface's
(``n^2 fs_s / fs <= n_s^2``); otherwise, and for a stream slower than the surface, there is no
match and the point is calibrated as any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np

from .bank import indicator_vector, window_indicators
from .settings import OperatingPoint

TOP_UP_SEED = 20260101


@dataclass
class RateMatch:
    """How a window at ``source_hz`` is judged at the surface's ``point.fs_hz``.

    Attributes:
        point: the operating point at the surface's rate and noise.
        up, down: the resampling ratio (``fs_s / fs = up / down``).
        top_up_rms: RMS of the white noise added after resampling, m/s^2.
    """

    point: OperatingPoint
    up: int
    down: int
    top_up_rms: float
    rng: np.random.Generator

    def vector(self, window: np.ndarray) -> np.ndarray:
        """The clearance indicators of ``window`` (at the stream's rate) at the surface's."""
        from scipy.signal import resample_poly

        x = resample_poly(window, self.up, self.down)
        if self.top_up_rms > 0:
            x = x + self.rng.normal(0.0, self.top_up_rms, x.size)
        return indicator_vector(window_indicators(x, self.point.fs_hz, self.point.config))


def rate_match(point: OperatingPoint, surface_fs_hz: float, surface_noise_rms: float
               ) -> RateMatch | None:
    """The :class:`RateMatch` of ``point`` onto a surface of that rate and noise, or None when
    the stream is not faster, the ratio is not a small fraction, or its noise in band is louder
    than the surface's."""
    if not point.fs_hz > surface_fs_hz:
        return None
    ratio = Fraction(surface_fs_hz / point.fs_hz).limit_denominator(1000)
    if abs(float(ratio) - surface_fs_hz / point.fs_hz) > 1e-9:
        return None
    in_band = point.noise_rms ** 2 * surface_fs_hz / point.fs_hz
    if in_band > surface_noise_rms ** 2 * (1 + 1e-9):
        return None
    top_up = math.sqrt(max(0.0, surface_noise_rms ** 2 - in_band))
    at = replace(point, fs_hz=float(surface_fs_hz), noise_rms=float(surface_noise_rms))
    return RateMatch(at, ratio.numerator, ratio.denominator, top_up,
                     np.random.default_rng(TOP_UP_SEED))

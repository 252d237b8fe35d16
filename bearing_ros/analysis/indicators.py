"""The scalar indicators of a window: RMS, kurtosis, crest factor, peak, spectral entropy and
spectral centroid (:func:`indicators`), from the window's :class:`Moments` and its Welch amplitude
spectrum.

Pure NumPy. RMS and peak are in the unit of the signal (``u``: m/s^2 for the simulator, g for the
CWRU records), the centroid in Hz, kurtosis, crest factor and entropy dimensionless. The moments
of blocks combine exactly, so a stream (:mod:`~bearing_ros.analysis.rolling`) keeps them per hop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spectra import Spectrum

INDICATORS: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "peak", "entropy", "centroid_hz")
"""Names of the scalar indicators of :func:`indicators`, in this order."""


@dataclass(frozen=True)
class Moments:
    """Count, mean, central sums M2..M4 and extremes of a block of samples.

    Blocks combine exactly (Pebay 2008, the pairwise update of central sums), which is how a
    stream keeps per-hop statistics and gets the window's without revisiting its samples.
    """

    n: int
    mean: float
    m2: float
    m3: float
    m4: float
    max: float
    min: float

    @classmethod
    def of(cls, x: np.ndarray) -> "Moments":
        mean = float(x.mean())
        d = x - mean
        d2 = d * d
        return cls(x.size, mean, float(d2.sum()), float((d2 * d).sum()), float((d2 * d2).sum()),
                   float(x.max()), float(x.min()))

    def __add__(self, other: "Moments") -> "Moments":
        na, nb = self.n, other.n
        n = na + nb
        delta = other.mean - self.mean
        m2 = self.m2 + other.m2 + delta ** 2 * na * nb / n
        m3 = (self.m3 + other.m3 + delta ** 3 * na * nb * (na - nb) / n ** 2
              + 3 * delta * (na * other.m2 - nb * self.m2) / n)
        m4 = (self.m4 + other.m4 + delta ** 4 * na * nb * (na * na - na * nb + nb * nb) / n ** 3
              + 6 * delta ** 2 * (na * na * other.m2 + nb * nb * self.m2) / n ** 2
              + 4 * delta * (na * other.m3 - nb * self.m3) / n)
        return Moments(n, self.mean + delta * nb / n, m2, m3, m4, max(self.max, other.max),
                       min(self.min, other.min))


def indicators(moments: Moments, spectrum: Spectrum,
               band_hz: tuple[float, float] | None = (0.0, 2000.0)) -> dict[str, float]:
    """The scalar indicators of a window.

    - ``rms``: root mean square about the mean, signal units.
    - ``kurtosis``: fourth standardised moment ``m4 / m2^2`` (Pearson; 3 for Gaussian noise).
    - ``peak``: largest deviation from the mean, signal units; ``crest_factor`` = peak / rms.
    - ``entropy``: normalised spectral Shannon entropy of the Welch power spectrum ``P_k`` over
      ``band_hz``: ``H = -sum p_k ln p_k / ln K``, ``p_k = P_k / sum P``, K bins; 0 for a single
      line, 1 for a flat spectrum. Dimensionless, independent of the signal's unit and scale.
    - ``centroid_hz``: spectral centroid, eq. (13), over ``band_hz`` (``None``: 0 .. fs/2) of the
      amplitude spectrum ``A_k``: ``sum f_k A_k / sum A_k``, Hz.

    A constant window gives zeros (no division by zero).
    """
    rms = math.sqrt(moments.m2 / moments.n)
    peak = max(moments.max - moments.mean, moments.mean - moments.min)
    f, a = spectrum.freqs_hz, spectrum.amplitude
    inside = np.ones(f.size, dtype=bool) if band_hz is None else \
        (f >= band_hz[0]) & (f <= band_hz[1])
    amp = a[inside]
    power = amp * amp
    total_a, total_p = float(amp.sum()), float(power.sum())
    if rms == 0.0 or total_a == 0.0 or amp.size < 2:
        return {"rms": rms, "kurtosis": 0.0, "crest_factor": 0.0, "peak": peak, "entropy": 0.0,
                "centroid_hz": 0.0}
    p = power[power > 0] / total_p
    return {
        "rms": rms,
        "kurtosis": moments.n * moments.m4 / moments.m2 ** 2,
        "crest_factor": peak / rms,
        "peak": peak,
        "entropy": float(-(p * np.log(p)).sum() / math.log(amp.size)),
        "centroid_hz": float((f[inside] * amp).sum() / total_a),
    }

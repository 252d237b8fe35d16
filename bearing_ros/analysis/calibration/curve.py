"""Indicators versus clearance: the :class:`Curve` of one operating point and condition.

The window indicators' mean and scatter per simulated clearance, their pooled correlation and the
nuisance columns, interpolated onto the fine grid; the marginal covariance and the cost of a
window at every clearance (the package docstring says how). The helpers :func:`invert`,
:func:`fisher_weights` and :func:`chi2_deviance` are shared with
:class:`~.surface.Surface`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.interpolate import PchipInterpolator

from ...io.files import replacing
from .settings import CLEARANCE_INDICATORS

SIGMA_FLOOR = {"rms": 0.01, "kurtosis": 0.01, "crest_factor": 0.01, "entropy": 0.002,
               "centroid_hz": 0.002}
"""Smallest scatter per indicator: absolute for log(rms) and entropy, relative to the mean for
the others. The simulation is deterministic but for the noise, so the windows' scatter alone
would trust the curves beyond their interpolation and the match of window phases."""

POOL_NODES = 5
"""Neighbouring calibration clearances whose window variance is pooled."""


def indicator_vector(features: Mapping[str, float]) -> np.ndarray:
    """The inverted indicators of a window, ``rms`` as its natural logarithm."""
    out = np.array([features[name] for name in CLEARANCE_INDICATORS], dtype=float)
    out[0] = math.log(max(out[0], 1e-300))
    return out


def invert(cov: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                     tuple[np.ndarray, np.ndarray]]:
    """Inverses and log-determinants (relative to their smallest) of covariances (..., k, k),
    in full and gain-free (``log(rms)`` left out)."""
    free = cov[..., 1:, 1:]
    logdets = [np.linalg.slogdet(c)[1] for c in (cov, free)]
    return ((np.linalg.inv(cov), np.linalg.inv(free)),
            (logdets[0] - logdets[0].min(), logdets[1] - logdets[1].min()))


def fisher_weights(slope: np.ndarray, cov: np.ndarray, gain_free: bool) -> dict[str, float]:
    """Each indicator's share of the Fisher information about the clearance, ``slope**2`` over
    its marginal variance, averaged over the grid (``slope`` (..., k), ``cov`` (..., k, k));
    ``gain_free``: ``log(rms)`` counts for nothing."""
    info = (slope ** 2 / np.diagonal(cov, axis1=-2, axis2=-1)).reshape(-1, slope.shape[-1])
    info = info.mean(axis=0)
    if gain_free:
        info[0] = 0.0
    total = info.sum()
    return {name: float(v / total) if total > 0 else 1 / info.size
            for name, v in zip(CLEARANCE_INDICATORS, info)}


def chi2_deviance(r: np.ndarray, inverses: tuple[np.ndarray, np.ndarray],
                  logdets: tuple[np.ndarray, np.ndarray], gain_free: bool
                  ) -> tuple[np.ndarray, np.ndarray]:
    """chi2 and deviance of residuals ``r`` (..., k) under precomputed inverses."""
    if gain_free:
        r = r[..., 1:]
    chi2 = (np.einsum("...jk,...k->...j", inverses[gain_free], r) * r).sum(axis=-1)
    return chi2, chi2 + logdets[gain_free]


@dataclass(frozen=True)
class Curve:
    """Indicators versus clearance for one operating point and condition.

    Attributes:
        condition: ``normal``, ``outer`` or ``inner``.
        clearances_um: the simulated clearances, um.
        mean, std: per clearance and indicator (:data:`CLEARANCE_INDICATORS`), std floored.
        corr: pooled correlation of the indicators (k x k).
        fine_um, fine_mean, fine_std: the same on the fine grid (PCHIP).
        fine_jac: (fine, k, p) the mean's move per prior standard deviation of each nuisance.
        nuisances: their names (:attr:`.settings.Nuisance.name` and ``+`` or ``-``: stepped up
            or down).
        gain_sigma: prior standard deviation of ``log(gain)`` (0: the gain is known; NaN:
            unknown, the gain-free cost is the one to use).
        weights: each indicator's share of the Fisher information under the marginal variance
            (nuisances and gain included; ``rms`` 0 when the gain is unknown), summing to 1.
    """

    condition: str
    clearances_um: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    corr: np.ndarray
    fine_um: np.ndarray
    fine_mean: np.ndarray
    fine_std: np.ndarray
    fine_jac: np.ndarray
    nuisances: tuple[str, ...] = ()
    gain_sigma: float = 0.0
    weights: dict[str, float] = field(init=False)
    _inv: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _logdet: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cov = self.covariance()
        inverses, logdets = invert(cov)
        slope = np.gradient(self.fine_mean, self.fine_um, axis=0)
        set_ = object.__setattr__
        set_(self, "_inv", inverses)
        set_(self, "_logdet", logdets)
        set_(self, "weights", fisher_weights(slope, cov, not self.gain_known))

    @property
    def gain_known(self) -> bool:
        """Whether the gain has a prior (else only the gain-free cost means anything)."""
        return math.isfinite(self.gain_sigma)

    def covariance(self) -> np.ndarray:
        """The marginal covariance (fine, k, k) of the indicators: scatter, nuisances, gain."""
        cov = self.fine_std[:, :, None] * self.corr[None] * self.fine_std[:, None, :]
        cov = cov + np.einsum("nkp,njp->nkj", self.fine_jac, self.fine_jac)
        cov[:, 0, 0] += self.gain_sigma ** 2 if self.gain_known else 0.0
        return cov

    @classmethod
    def from_windows(cls, condition: str, clearances_um: Sequence[float], windows: np.ndarray,
                     fine_step_um: float, jac: np.ndarray | None = None,
                     nuisances: tuple[str, ...] = (), gain_sigma: float = 0.0) -> "Curve":
        """Build from indicator vectors ``windows`` of shape (clearances, windows, k) and the
        nuisance columns ``jac`` (clearances, k, p), per prior standard deviation."""
        c = np.asarray(clearances_um, dtype=float)
        mean = windows.mean(axis=1)
        var = windows.var(axis=1, ddof=1) if windows.shape[1] > 1 else np.zeros_like(mean)
        # A few windows per clearance estimate the scatter poorly: pool the variance over
        # POOL_NODES neighbouring clearances.
        # Between the nodes the curve is only known by interpolation: where it bends or jumps
        # (the healthy bearing's indicators jump from one clearance to the next) a node's
        # departure from the mean of its neighbours, halved, is added to the scatter.
        bend = np.zeros_like(mean)
        if c.size >= 3:
            bend[1:-1] = 0.5 * (mean[1:-1] - 0.5 * (mean[:-2] + mean[2:]))
            bend[0], bend[-1] = bend[1], bend[-2]
        kernel = np.ones(min(POOL_NODES, c.size))
        norm = np.convolve(np.ones(c.size), kernel, mode="same")
        var = np.stack([np.convolve(v, kernel, mode="same") / norm
                        for v in (var + bend ** 2).T], axis=1)
        std = np.sqrt(var)
        floor = np.array([SIGMA_FLOOR[name] for name in CLEARANCE_INDICATORS])
        relative = np.array([name not in ("rms", "entropy") for name in CLEARANCE_INDICATORS])
        std = np.maximum(std, np.where(relative, floor * np.abs(mean), floor))
        dev = (windows - mean[:, None, :]) / std[:, None, :]
        flat = dev.reshape(-1, dev.shape[-1])
        cov = flat.T @ flat / max(flat.shape[0] - c.size, 1)
        scale = np.sqrt(np.clip(np.diag(cov), 1e-12, None))
        corr = cov / np.outer(scale, scale)
        corr = 0.8 * corr + 0.2 * np.eye(corr.shape[0])  # shrink toward independence
        fine = np.arange(c[0], c[-1] + 1e-9, fine_step_um)
        fine_mean = PchipInterpolator(c, mean, axis=0)(fine)
        fine_std = PchipInterpolator(c, std, axis=0)(fine)
        if jac is None or jac.shape[2] == 0:
            fine_jac = np.zeros((fine.size, mean.shape[1], 0))
        else:
            fine_jac = PchipInterpolator(c, jac, axis=0)(fine)
        return cls(condition, c, mean, std, corr, fine, fine_mean, fine_std, fine_jac,
                   tuple(nuisances), float(gain_sigma))

    @property
    def widths_mm(self) -> np.ndarray:
        """One curve holds no spall width (as a healthy bearing's :class:`~.surface.Surface`)."""
        return np.array([math.nan])

    def cost(self, features: Mapping[str, float], gain_free: bool = False
             ) -> tuple[np.ndarray, np.ndarray]:
        """At every fine-grid clearance: chi2 of the window under the marginal covariance, and
        the same plus the covariance's log-determinant (relative to its smallest), the deviance
        the estimate minimises. ``gain_free``: without ``log(rms)``, the gain unbounded."""
        r = indicator_vector(features)[None, :] - self.fine_mean
        return chi2_deviance(r, self._inv, self._logdet, gain_free)

    def save(self, path: Path) -> None:
        """Write the curve to ``path`` (npz) atomically (a reader never sees half a file) and
        never through a link (:func:`~bearing_ros.io.files.replacing`)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path) as handle:
            np.savez(handle, condition=self.condition, clearances_um=self.clearances_um,
                     mean=self.mean, std=self.std, corr=self.corr, fine_um=self.fine_um,
                     fine_mean=self.fine_mean, fine_std=self.fine_std, fine_jac=self.fine_jac,
                     nuisances=json.dumps(list(self.nuisances)), gain_sigma=self.gain_sigma)

    @classmethod
    def load(cls, path: Path) -> "Curve":
        """Read a curve written by :meth:`save`.

        Raises:
            OSError, ValueError, KeyError: for a missing or damaged file.
        """
        with np.load(path) as data:
            return cls(str(data["condition"]), data["clearances_um"], data["mean"], data["std"],
                       data["corr"], data["fine_um"], data["fine_mean"], data["fine_std"],
                       data["fine_jac"], tuple(json.loads(str(data["nuisances"]))),
                       float(data["gain_sigma"]))

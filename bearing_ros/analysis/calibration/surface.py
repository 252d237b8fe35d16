"""Indicators over clearance x spall width: the :class:`Surface` the estimate searches.

The spall width moves the fault curves far more than the clearance does, so it is a dimension of
its own: the curves of the calibrated widths, linear in width between them; the cost of a window
at every (width, clearance), alone or relative to a :class:`~.baseline.Baseline`, and the
baseline a window of known clearance gives.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from .baseline import WIDTH_SHRINK_MM, Baseline
from .curve import Curve, chi2_deviance, fisher_weights, indicator_vector, invert
from .settings import CLEARANCE_INDICATORS

WIDTH_STEP_MM = 0.05
"""Spacing of the width grid the inversion searches (linear between calibrated widths), mm."""


class Surface:
    """Indicators over clearance x spall width: the :class:`Curve` of each calibrated width
    (ascending; one for a healthy bearing), linear in width between them on a
    :data:`WIDTH_STEP_MM` grid, every width with the nuisance columns of ``jac_from``.

    Attributes:
        widths_mm: the width grid searched, mm (NaN alone for a healthy bearing).
        fine_um: the clearance grid, um.
        weights: the indicators' weights of ``jac_from``.
        gain_known: whether the gain has a prior (:attr:`Curve.gain_known`).
        condition: the curves' condition.
        nuisances: the names of the nuisance columns (:attr:`Curve.nuisances`).
    """

    def __init__(self, widths_mm: Sequence[float], curves: Sequence[Curve],
                 jac_from: Curve) -> None:
        w = np.asarray(widths_mm, dtype=float)
        if len(curves) == 1:
            grid, lo, t = w, np.zeros(1, dtype=int), np.zeros(1)
        else:
            grid = np.round(np.arange(w[0], w[-1] + 1e-9, WIDTH_STEP_MM), 9)
            lo = np.clip(np.searchsorted(w, grid, side="right") - 1, 0, w.size - 2)
            t = (grid - w[lo]) / (w[lo + 1] - w[lo])
        mean = np.stack([c.fine_mean for c in curves])
        std = np.stack([c.fine_std for c in curves])
        corr = np.stack([np.broadcast_to(c.corr, (c.fine_um.size, *c.corr.shape))
                         for c in curves])
        hi = np.minimum(lo + 1, w.size - 1)

        def between(a: np.ndarray) -> np.ndarray:
            return (1 - t)[(...,) + (None,) * (a.ndim - 1)] * a[lo] \
                + t[(...,) + (None,) * (a.ndim - 1)] * a[hi]

        self.widths_mm = grid
        self.fine_um = jac_from.fine_um
        self.weights = jac_from.weights
        self.mean = between(mean)
        s = between(std)
        self._scatter = s[..., :, None] * between(corr) * s[..., None, :]
        self._jac = jac_from.fine_jac
        self.gain_known = jac_from.gain_known
        self.condition = jac_from.condition
        self.nuisances = jac_from.nuisances
        cov = self._scatter + np.einsum("nkp,njp->nkj", self._jac, self._jac)[None]
        cov[..., 0, 0] += jac_from.gain_sigma ** 2 if self.gain_known else 0.0
        self._inv, self._logdet = invert(cov)
        self._given: tuple[Baseline, tuple, tuple, dict[str, float]] | None = None

    def cost(self, features: Mapping[str, float], gain_free: bool = False,
             baseline: Baseline | None = None) -> tuple[np.ndarray, np.ndarray]:
        """chi2 and deviance (widths, clearances), as :meth:`Curve.cost`. ``baseline``
        (:meth:`baseline`): relative to it, ``log(rms)`` included: the mean moved by the
        baseline's offset, the covariance the window's scatter plus the offset's plus the
        nuisances' effect on the change from the baseline's clearance (``J(c) - J(c_b)``, at
        their priors); widths more than :data:`WIDTH_SHRINK_MM` below the baseline's are out."""
        r = indicator_vector(features) - self.mean
        if baseline is None:
            return chi2_deviance(r, self._inv, self._logdet, gain_free)
        _, inverses, logdets, _ = self._relative_to(baseline)
        chi2, deviance = chi2_deviance(r - baseline.offset, inverses, logdets, gain_free)
        if math.isfinite(baseline.width_mm):
            out = (self.widths_mm < baseline.width_mm - WIDTH_SHRINK_MM - 1e-9)[:, None]
            chi2, deviance = np.where(out, np.inf, chi2), np.where(out, np.inf, deviance)
        return chi2, deviance

    def _relative_to(self, baseline: Baseline) -> tuple[Baseline, tuple, tuple,
                                                         dict[str, float]]:
        """The inverses, log-determinants and weights of the covariance given ``baseline``
        (the last baseline's are kept)."""
        if self._given is None or self._given[0] is not baseline:
            d = self._jac - baseline.columns(self.nuisances)[None]
            cov = self._scatter + baseline.scatter + np.einsum("nkp,njp->nkj", d, d)[None]
            slope = np.gradient(self.mean, self.fine_um, axis=1)
            self._given = (baseline, *invert(cov), fisher_weights(slope, cov, False))
        return self._given

    def weights_given(self, baseline: Baseline | None) -> dict[str, float]:
        """:attr:`weights`, or the indicators' weights relative to ``baseline``."""
        return self.weights if baseline is None else self._relative_to(baseline)[3]

    def baseline(self, features: Mapping[str, float], clearance_um: float,
                 clearance_sd_um: float = 0.0) -> Baseline:
        """A baseline from a window of known clearance: its indicators ``features`` at
        ``clearance_um`` (uncertain by ``clearance_sd_um``, e.g. the spread of an ISO class);
        the spall width is the one whose curve explains it best (gain-free).

        Raises:
            ValueError: for a clearance outside the calibrated range.
        """
        c = self.fine_um
        if not c[0] - 1e-9 <= clearance_um <= c[-1] + 1e-9:
            raise ValueError(f"baseline clearance {clearance_um:g} um outside the calibrated "
                             f"range {c[0]:g}-{c[-1]:g} um")
        i = int(np.argmin(np.abs(c - clearance_um)))
        chi2, deviance = self.cost(features, gain_free=True)
        j = int(np.argmin(deviance[:, i]))
        slope = np.gradient(self.mean[j], c, axis=0)[i]
        scatter = self._scatter[j, i] + np.outer(slope, slope) * clearance_sd_um ** 2
        return Baseline(indicator_vector(features) - self.mean[j, i], scatter, self._jac[i],
                        self.nuisances, self.condition, float(clearance_um),
                        float(clearance_sd_um), float(self.widths_mm[j]),
                        float(chi2[j, i]) / (len(CLEARANCE_INDICATORS) - 1))

"""The bank: indicator windows of every prior rig draw at one operating point, and the mixture
likelihood a window is judged by.

:func:`simulate_node` runs the batch integrator over the draws (:mod:`~.prior`) x the clearance
nodes of one (operating point, condition); each record is ``gain x acceleration + noise`` and
gives :attr:`~.settings.CalibrationSettings.windows` back-to-back windows of indicators.
:class:`Bank` keeps their means per draw and clearance, the window covariance pooled over the
draws and the draws' spread. :class:`Mixture` is the likelihood of a record at one operating
point, made of the banks of the surrounding nodes (:mod:`~.surface`) and precomputed when the
point changes (about 15 ms), so that a window costs a fraction of a millisecond:

    L(c) = sum_p s_p sum_m w_m sum_j t_pj(c) N(f; mu_p[m, j], S_pj),
    S_pj = Sw_pj (1/n + 1/n_bank) + h^2 C_pj + floor^2

``p`` the nodes (share ``s_p``, each's clearance axis scaled to this load: see
:mod:`~.surface`), ``m`` the draws (weights ``w_m``: uniform, or a baseline's posterior),
``t_pj(c)`` the linear-interpolation weights of ``c`` between the clearance nodes (a record
between two nodes may look like either: a healthy bearing's indicators jump between them), ``n``
the record's windows, ``C_pj`` the draws' spread (the kernel ``h`` covers rigs between draws) and
a floor per indicator. The estimate is the posterior median under a flat prior on clearance; the
interval the union of the central 95 % and the 95 % profile over the draws (the best draw's
-2 log likelihood within 3.84 of its minimum), each end widened by the clearance nodes' spacing
at this point (the bank's resolution: between two nodes the likelihood is their interpolation,
which cannot place a draw's quiet/rattling threshold inside the node interval; the carry bench's
quiet healthy records at the threshold, e.g. 45 um at 2000 N, fell just outside); no estimate
when no draw explains the window (best chi2 above
:attr:`~.settings.CalibrationSettings.guard`). The spall width is the draws' posterior mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ...physics.model import Model, make_model
from ..diagnostics_config import DiagnosticsConfig
from ..indicators import Moments, indicators
from ..spectra import amplitude_spectrum
from .prior import apply_draw
from .settings import CLEARANCE_INDICATORS, CalibrationSettings, OperatingPoint

K = len(CLEARANCE_INDICATORS)
FLOOR = np.array([0.01, 0.01, 0.01, 0.002, 0.002])
"""Smallest scatter per indicator (``log(rms)``, kurtosis, crest factor, entropy, centroid):
absolute for ``log(rms)`` and entropy, relative to the draws' mean for the others."""
RELATIVE_FLOOR = np.array([False, True, True, False, True])
PROFILE_DELTA = 3.84
"""-2 log likelihood increase that bounds the profile interval (chi2, 1 dof, 95 %)."""
CASES_PER_CALL = 64
"""Records per batch-integrator call (bounds the memory: 64 x 2.3 s x 25.6 kHz x 2 channels)."""


def indicator_vector(features: dict[str, float]) -> np.ndarray:
    """The :data:`CLEARANCE_INDICATORS` of a window as a vector, ``rms`` as its logarithm."""
    v = np.array([features[name] for name in CLEARANCE_INDICATORS], dtype=float)
    v[0] = math.log(max(v[0], 1e-300))
    return v


def window_indicators(x: np.ndarray, fs_hz: float,
                      config: DiagnosticsConfig) -> dict[str, float]:
    """The indicators of one window, as :func:`~bearing_ros.analysis.diagnostics.analyze`
    computes them."""
    return indicators(Moments.of(x), amplitude_spectrum(x, fs_hz, config.segment_s),
                      config.centroid_band_hz)


def record_windows(x: np.ndarray, fs_hz: float, window_s: float,
                   config: DiagnosticsConfig) -> np.ndarray:
    """Indicator vectors (n, k) of the back-to-back windows of ``window_s`` of a record."""
    n = int(round(window_s * fs_hz))
    return np.array([indicator_vector(window_indicators(x[i:i + n], fs_hz, config))
                     for i in range(0, x.size - n + 1, n)])


def node_cases(point: OperatingPoint, condition: str, settings: CalibrationSettings,
               draws: np.ndarray) -> list[tuple[Model, float]]:
    """The models and sensor gains of a node's records, draw-major (see
    :func:`simulate_node`)."""
    cases = []
    for draw in draws:
        for c in settings.clearances_um:
            op, structure, gain = apply_draw(settings.prior, draw,
                                             point.operating(condition, c), point.structure)
            cases.append((make_model(point.bearing, op, structure), gain))
    return cases


def simulate_node(point: OperatingPoint, condition: str, settings: CalibrationSettings,
                  draws: np.ndarray, progress: Callable[[float], None] | None = None
                  ) -> np.ndarray:
    """Indicator windows (M, C, W, k) of the draws x clearance nodes at one point, float32.

    Record ``i`` (draw-major) has the integrator seed ``settings.seed + i`` and its own noise
    stream (``settings.seed``, ``i``), so any slice of the node can be made again alike.
    ``progress``, when given, is called with the fraction of the records simulated, 0-1, after
    every block the batch integrator runs."""
    from ...physics.batch import simulate_batch

    cases = node_cases(point, condition, settings, draws)
    n_win = int(round(point.window_s * point.fs_hz))
    w = settings.windows
    out = np.empty((len(cases), w, K), dtype=np.float32)
    for lo in range(0, len(cases), CASES_PER_CALL):
        part = cases[lo:lo + CASES_PER_CALL]
        within = None if progress is None else \
            (lambda f, lo=lo, n=len(part): progress((lo + f * n) / len(cases)))
        acc = simulate_batch([m for m, _ in part], w * point.window_s, point.fs_hz,
                             settle_s=settings.settle_s, seed=settings.seed + lo,
                             progress=within)[:, point.channel]
        for j, (_, gain) in enumerate(part):
            rng = np.random.default_rng((settings.seed, lo + j))
            x = gain * acc[j] + rng.normal(0.0, point.noise_rms, acc[j].size)
            for k in range(w):
                out[lo + j, k] = indicator_vector(window_indicators(
                    x[k * n_win:(k + 1) * n_win], point.fs_hz, point.config))
    return out.reshape(len(draws), len(settings.clearances_um), w, K)


@dataclass(frozen=True)
class Bank:
    """One node's windows reduced: what the mixture needs.

    Attributes:
        condition: normal, outer, inner or ball.
        clearances_um: the clearance nodes (C,), um.
        mu: mean indicators per draw and clearance (M, C, k).
        sw: window covariance per clearance, pooled over the draws (C, k, k).
        n_bank: windows per record.
    """

    condition: str
    clearances_um: np.ndarray
    mu: np.ndarray
    sw: np.ndarray
    n_bank: int

    @classmethod
    def from_windows(cls, condition: str, clearances_um: Sequence[float],
                     windows: np.ndarray) -> "Bank":
        """From :func:`simulate_node`'s windows (M, C, W, k)."""
        x = np.asarray(windows, dtype=float)
        m, _, w, _ = x.shape
        mu = x.mean(axis=2)
        dev = x - mu[:, :, None, :]
        sw = np.einsum("mcwk,mcwj->ckj", dev, dev) / (m * (w - 1))
        return cls(condition, np.asarray(clearances_um, dtype=float), mu, sw, w)

    def covariance(self, n_windows: int, kernel: float) -> np.ndarray:
        """S_j (C, k, k) of a record of ``n_windows`` (see the module docstring)."""
        d = self.mu - self.mu.mean(axis=0)
        spread = np.einsum("mck,mcj->ckj", d, d) / max(1, self.mu.shape[0] - 1)
        floor = np.where(RELATIVE_FLOOR, FLOOR * np.abs(self.mu.mean(axis=0)), FLOOR)
        extra = np.einsum("ck,kj->ckj", floor ** 2, np.eye(K))
        return self.sw * (1.0 / n_windows + 1.0 / self.n_bank) + kernel ** 2 * spread + extra

    def save(self, path: Path) -> None:
        """As ``.npz``, atomically (a reader never sees half a file) and never through a link
        (:func:`~bearing_ros.io.files.replacing`)."""
        from ...io.files import replacing

        path.parent.mkdir(parents=True, exist_ok=True)
        with replacing(path) as handle:
            np.savez(handle, condition=self.condition, clearances_um=self.clearances_um,
                     mu=self.mu, sw=self.sw, n_bank=self.n_bank)

    @classmethod
    def load(cls, path: Path) -> "Bank":
        """Read a bank written by :meth:`save`.

        Raises:
            OSError, ValueError, KeyError: for a missing or damaged file.
        """
        with np.load(path) as z:
            return cls(str(z["condition"]), z["clearances_um"].astype(float),
                       z["mu"].astype(float), z["sw"].astype(float), int(z["n_bank"]))


def interpolation_weights(nodes: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Linear-interpolation weights (F, C) of clearances ``c`` on ``nodes`` (clipped)."""
    c = np.clip(c, nodes[0], nodes[-1])
    lo = np.clip(np.searchsorted(nodes, c, side="right") - 1, 0, nodes.size - 2)
    t = (c - nodes[lo]) / (nodes[lo + 1] - nodes[lo])
    out = np.zeros((c.size, nodes.size))
    out[np.arange(c.size), lo] = 1 - t
    out[np.arange(c.size), lo + 1] += t
    return out


@dataclass(frozen=True)
class Judgement:
    """A record judged by a :class:`Mixture`.

    Attributes:
        clearance_um, low_um, high_um: posterior median and interval, um (NaN estimate when no
            draw explains the record; the interval then is the best fit's).
        best_chi2: the best component's chi2.
        reduced_cost: ``best_chi2 / k``.
        share: each draw's posterior share (M,).
        width_mm, width_low_mm, width_high_mm: the draws' posterior mean spall width and its
            central 95 %, mm (NaN without a width coordinate or for a healthy bearing).
        answered: a draw explains the record (best chi2 within the guard).
    """

    clearance_um: float
    low_um: float
    high_um: float
    best_chi2: float
    reduced_cost: float
    share: np.ndarray
    width_mm: float
    width_low_mm: float
    width_high_mm: float
    answered: bool


class Mixture:
    """The mixture likelihood of a record at one operating point (module docstring).

    Args:
        parts: (bank, share, scale) of each node: its share of the point, and the factor that
            takes this point's clearance to the node's (:mod:`~.surface`).
        fine_um: the clearance grid the estimate is given on, um.
        n_windows: windows the record's indicators are the mean of.
        kernel, guard: :class:`~.settings.CalibrationSettings`'s.
        widths_mm: each draw's spall width (M,), or None.
        gain_free: without ``log(rms)`` (a sensor gain then reaches the result only through the
            signal-to-noise ratio).
    """

    def __init__(self, parts: Sequence[tuple[Bank, float, float]], fine_um: np.ndarray,
                 n_windows: int, kernel: float, guard: float,
                 widths_mm: np.ndarray | None = None, gain_free: bool = False) -> None:
        idx = slice(1, None) if gain_free else slice(None)
        mus, invs, logdets, weights = [], [], [], []
        for bank, share, scale in parts:
            s = bank.covariance(n_windows, kernel)[:, idx, idx]
            mus.append(bank.mu[:, :, idx])
            invs.append(np.linalg.inv(s))
            logdets.append(np.linalg.slogdet(s)[1])
            weights.append(share * interpolation_weights(bank.clearances_um, fine_um * scale))
        self.condition = parts[0][0].condition
        self.fine_um = np.asarray(fine_um, dtype=float)
        self.mu = np.concatenate(mus, axis=1)          # (M, P*C, k)
        # whitened: chi2 = |(f - mu) L|^2 with inv = L L^T, so a window costs one small product
        self._white = np.linalg.cholesky(np.concatenate(invs))   # (P*C, k, k)
        self._mu_white = np.einsum("mck,ckj->mcj", self.mu, self._white)
        self.logdet = np.concatenate(logdets)          # (P*C,)
        self.t = np.concatenate(weights, axis=1)       # (F, P*C)
        self.guard = guard
        self.widths_mm = widths_mm if self.condition != "normal" else None
        self.k = self.mu.shape[2]
        self.gain_free = gain_free
        bank = max(parts, key=lambda p: p[1])[0]
        slope = np.gradient(bank.mu.mean(axis=0)[:, idx], bank.clearances_um, axis=0)
        info = slope ** 2 * np.einsum("ckk->ck", np.linalg.inv(
            bank.covariance(n_windows, kernel)[:, idx, idx]))
        self.information = info / np.maximum(info.sum(axis=1, keepdims=True), 1e-300)
        self._nodes = bank.clearances_um
        self._index = idx
        # the clearance nodes' largest spacing at this point, um (each node's axis scaled)
        self.resolution_um = max(float(np.max(np.diff(b.clearances_um))) / scale
                                 for b, _, scale in parts)

    @property
    def draws(self) -> int:
        return self.mu.shape[0]

    def loglik(self, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """chi2 and log likelihood (M, P*C) of an indicator vector (k,)."""
        z = np.einsum("k,ckj->cj", features[self._index], self._white)[None] - self._mu_white
        chi2 = np.einsum("mck,mck->mc", z, z)
        return chi2, -0.5 * (chi2 + self.logdet[None])

    def best_chi2(self, features: np.ndarray) -> float:
        """The best component's chi2 (how well any draw explains the window), alone."""
        return float(self.loglik(features)[0].min())

    def judge(self, features: np.ndarray, weights: np.ndarray | None = None) -> Judgement:
        """The clearance of a record's indicator vector (k,: :func:`indicator_vector`);
        ``weights``: the draws' weights (a baseline's posterior; None: uniform)."""
        chi2, ll = self.loglik(features)
        m = self.draws
        w = np.full(m, 1.0 / m) if weights is None else np.asarray(weights, dtype=float)
        e = np.exp(ll - ll.max()) * w[:, None]                 # (M, P*C)
        post = self.t @ e.sum(axis=0)
        cdf = np.cumsum(post)
        cdf /= cdf[-1]
        fine = self.fine_um
        last = fine.size - 1
        median = float(fine[min(np.searchsorted(cdf, 0.5), last)])
        low = float(fine[min(np.searchsorted(cdf, 0.025), last)])
        high = float(fine[min(np.searchsorted(cdf, 0.975), last)])
        profile = (e * m) @ self.t.T                          # (M, F), each draw's likelihood
        best = profile.max(axis=0)
        inside = np.flatnonzero(best >= best.max() * math.exp(-0.5 * PROFILE_DELTA))
        low, high = min(low, float(fine[inside[0]])), max(high, float(fine[inside[-1]]))
        low = max(float(fine[0]), low - self.resolution_um)
        high = min(float(fine[-1]), high + self.resolution_um)
        share = e.sum(axis=1)
        share /= share.sum()
        best_chi2 = float(chi2.min())
        width = width_low = width_high = math.nan
        if self.widths_mm is not None:
            width = float(share @ self.widths_mm)
            order = np.argsort(self.widths_mm)
            cw = np.cumsum(share[order])
            width_low = float(self.widths_mm[order][min(np.searchsorted(cw, 0.025), m - 1)])
            width_high = float(self.widths_mm[order][min(np.searchsorted(cw, 0.975), m - 1)])
        answered = best_chi2 <= self.guard
        return Judgement(median if answered else math.nan, low, high, best_chi2,
                         best_chi2 / self.k, share, width, width_low, width_high, answered)

    def weights_at(self, clearance_um: float) -> dict[str, float]:
        """Each indicator's share of the Fisher information of the draws' mean curve at a
        clearance (the node nearest it; the largest node's bank)."""
        if not math.isfinite(clearance_um):
            return {}
        j = int(np.argmin(np.abs(self._nodes - clearance_um)))
        names = CLEARANCE_INDICATORS[self._index]
        return {n: float(v) for n, v in zip(names, self.information[j])}

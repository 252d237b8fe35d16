"""Clearance calibration: indicator-versus-clearance curves simulated with the model.

Pure NumPy/SciPy, no ROS. Signals are sensor acceleration in m/s^2 (the unit of the model); the
clearance is in micrometres.

For one operating point (:class:`OperatingPoint`: bearing, speed, load, sample rate, defect size,
sensor noise, channel, window) and one condition (normal, outer, inner), the batch integrator
simulates a grid of clearances (:class:`CalibrationSettings`, 0-150 um in 5 um steps), and every
window of every case gives the indicators of :data:`CLEARANCE_INDICATORS` (``rms`` as its
logarithm). Per clearance the mean and the scatter over the windows and, pooled over all
clearances, the correlation of the indicators make a :class:`Curve`, interpolated (PCHIP,
shape-preserving) onto a 0.5 um grid. The scatter is pooled over neighbouring clearances,
includes half of each node's departure from the mean of its neighbours (what interpolation cannot
know between nodes) and is floored (:data:`SIGMA_FLOOR`).

**What the rig does not tell: nuisances.** The rig is never the model exactly. A curve also holds,
per clearance, how its mean moves when each quantity of :attr:`CalibrationSettings.nuisances` (load,
housing and contact damping, housing mass) moves by one prior standard deviation, up and down (two
columns each, so an effect that is not linear in the quantity is covered both ways): the difference
of a run with the quantity stepped (:class:`Nuisance`) from the nominal run, over the first
:data:`NUISANCE_WINDOWS` windows with the same noise (common random numbers, so the difference is
the effect, not the noise), divided by the prior standard deviations the step spans. The sensor's
gain moves ``log(rms)`` by ``log(gain)`` (the other indicators only through the signal-to-noise
ratio; :attr:`CalibrationSettings.gain_prior`, by default unknown). The clearance's likelihood is
marginalised over all of them in the linear-Gaussian approximation: at every clearance the
indicators' covariance is ``D R D + J J^T + g g^T`` (``D`` the scatter, ``R`` the correlation, ``J``
the nuisance columns, ``g`` the gain column), so a quantity the rig may differ in widens the
interval instead of moving a tight one. :meth:`Curve.cost` also gives the gain-free cost (the gain
unbounded: ``log(rms)`` dropped from the marginal), which a gain error changes only through the
signal-to-noise ratio: the fault decision uses it.

**The spall width** moves the fault curves far more than the clearance does, so it is no
linearised nuisance but a dimension of its own: a :class:`Surface` holds the curves of the spall
widths :data:`WIDTH_OFFSETS_MM` around the stated one (each a curve of the store; the nuisance
columns are the stated width's), linear in width between them, and the estimate profiles the
clearance over the width (and estimates the width).

**A baseline** (:class:`Baseline`, :meth:`Surface.baseline`): a window of the rig at a known
clearance gives the offset of its indicators from the surface there, which
:meth:`Surface.cost` carries to every clearance; the nuisance columns then only enter through
how they change the indicators between the baseline's clearance and another
(:mod:`bearing_ros.analysis.estimator` says how the estimate uses it).

A :class:`Calibrator` makes curves on demand and keeps them in the store it is given
(:mod:`bearing_ros.analysis.store`: memory, or disk shared between processes), keyed by
:func:`calibration_key`: the operating point, the settings, a hash of every source file the curves
depend on and the versions of NumPy, SciPy and numba, so a code change never reuses a stale curve.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import threading
from collections import OrderedDict
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..limits import LIMITS
from ..physics import SIMULATION_SOURCES
from ..physics.bearing import Bearing
from ..physics.model import Operating, Structure, make_model
from . import diagnostics as dg
from .store import CurveStore, MemoryStore

CLEARANCE_INDICATORS: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "entropy",
                                         "centroid_hz")
"""Indicators the clearance estimate inverts (``rms`` enters as ``log(rms)``).

The paper study (``bearing-ros sweep``, :func:`bearing_ros.study.sweep.indicator_ranking`) ranks
peak, RMS and the envelope fault lines highest for defective bearings. Peak is RMS times crest
factor, both inverted here; the envelope line amplitudes are left out because the demodulation band
the kurtogram picks changes between neighbouring clearances and with it their scale. How much each
indicator counts is measured again at every operating point: the Fisher information of its
calibration curve (:attr:`Curve.weights`)."""

SIGMA_FLOOR = {"rms": 0.01, "kurtosis": 0.01, "crest_factor": 0.01, "entropy": 0.002,
               "centroid_hz": 0.002}
"""Smallest scatter per indicator: absolute for log(rms) and entropy, relative to the mean for
the others. The simulation is deterministic but for the noise, so the windows' scatter alone
would trust the curves beyond their interpolation and the match of window phases."""

POOL_NODES = 5
"""Neighbouring calibration clearances whose window variance is pooled."""

CALIBRATION_FORMAT = 2

NUISANCE_WINDOWS = 2
"""Windows of a stepped run (the first ones of the nominal run, same noise)."""


# --- operating point and calibration settings ----------------------------------------------------

@dataclass(frozen=True)
class OperatingPoint:
    """What a calibration depends on besides the clearance and the condition.

    Attributes:
        bearing: geometry.
        rpm: shaft speed, rev/min.
        load_n: radial load, N.
        fs_hz: sample rate of the signal, Hz.
        defect_width_mm, defect_depth_mm: assumed spall size, mm.
        noise_rms: sensor noise of the signal, m/s^2 (simulated into the calibration).
        channel: 0 for X_r'', 1 for Y_r'' (the load direction).
        window_s: analysis window, s (the indicators depend on it, e.g. the crest factor).
        structure: the rig.
        config: the indicator settings (segment length, centroid band).
    """

    bearing: Bearing
    rpm: float
    load_n: float
    fs_hz: float
    defect_width_mm: float = Operating.defect_width_mm
    defect_depth_mm: float = Operating.defect_depth_mm
    noise_rms: float = 0.0
    channel: int = 1
    window_s: float = 1.0
    structure: Structure = Structure()
    config: dg.DiagnosticsConfig = dg.DiagnosticsConfig()

    def __post_init__(self) -> None:
        Operating(rpm=self.rpm, load_n=self.load_n, defect_width_mm=self.defect_width_mm,
                  defect_depth_mm=self.defect_depth_mm)  # validates the ranges
        if not (math.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise ValueError(f"fs_hz must be positive, got {self.fs_hz}")
        if not (math.isfinite(self.noise_rms) and self.noise_rms >= 0):
            raise ValueError(f"noise_rms must be non-negative, got {self.noise_rms}")
        if self.channel not in (0, 1):
            raise ValueError(f"channel must be 0 (x) or 1 (y), got {self.channel}")
        if not self.window_s > 0:
            raise ValueError(f"window_s must be positive, got {self.window_s}")

    def operating(self, condition: str, clearance_um: float) -> Operating:
        return Operating(rpm=self.rpm, load_n=self.load_n, clearance_um=clearance_um,
                         condition=condition, defect_width_mm=self.defect_width_mm,
                         defect_depth_mm=self.defect_depth_mm)


@dataclass(frozen=True)
class Nuisance:
    """A quantity the assumed rig or operating point may be off in, and its prior.

    Attributes:
        name: ``load_n`` or a :class:`~bearing_ros.physics.model.Structure` field.
        step: the stepped run's factor.
        sigmas: prior standard deviations the step spans (2: the step is the 95 % half-range).
    """

    name: str
    step: float
    sigmas: float = 2.0

    def stepped(self, point: "OperatingPoint", up: bool = True) -> "OperatingPoint":
        """``point`` with this quantity stepped up (times ``step``) or down (over it); a step
        beyond the field's range is left out (the point unchanged)."""
        on_point = self.name == "load_n"
        old = getattr(point if on_point else point.structure, self.name)
        new = old * self.step if up else old / self.step
        if not LIMITS[self.name].contains(new):
            new = old
        if on_point:
            return replace(point, **{self.name: new})
        return replace(point, structure=replace(point.structure, **{self.name: new}))


NUISANCES: tuple[Nuisance, ...] = (
    Nuisance("load_n", 1.1),                        # +/-10 % of the stated load
    Nuisance("housing_damping_ns_per_m", 2.0),      # x/÷ 2
    Nuisance("contact_damping_ratio", 2.0),         # x/÷ 2 (0.05-0.2 about 0.1)
    Nuisance("housing_mass_kg", 1.2),               # +/-20 %
)
"""The default nuisances: each step is the 95 % half-range of its prior."""

GAIN_PRIOR: float | None = None
"""Default 95 % half-range of the sensor's gain, relative; None: unknown (the clearance from the
gain-free indicators alone). Measured with ``bearing-ros bench-monitor --mismatch``: a prior of
+/-10 % (0.1; accelerometers are specified to +/-5-10 %) gave 89.3 % honest cases over the grid,
against 95.2 % with the gain unknown (where only the gain was off by <= 10 %: MAE 4.1 against
5.0 um, intervals 43 against 54 um wide): a gain far off, or several quantities at once, moved
the estimate with a consistent fit."""

WIDTH_OFFSETS_MM: tuple[float, ...] = (-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4)
"""Spall widths calibrated around the stated one, mm (those below :data:`MIN_WIDTH_MM` left
out): the range the spall width is searched in."""
MIN_WIDTH_MM = 0.1
WIDTH_STEP_MM = 0.05
"""Spacing of the width grid the inversion searches (linear between calibrated widths), mm."""


@dataclass(frozen=True)
class CalibrationSettings:
    """How a curve is made.

    Attributes:
        clearances_um: simulated clearances, um (ascending).
        windows: windows per clearance, back to back (they must not overlap: overlapping
            windows share their noise and would understate the scatter).
        settle_s: simulated time discarded before the first window, s.
        seed: noise seed of the calibration runs.
        fine_step_um: spacing of the interpolated grid the inversion searches, um.
        nuisances: what the rig may be off in (:class:`Nuisance`; empty: the model is the rig).
        gain_prior: 95 % half-range of the sensor's gain, relative (0: the gain is known; None:
            unknown, ``log(rms)`` left out of the clearance estimate).
        width_offsets_mm: the spall widths of a fault's :class:`Surface`, around the stated one.
    """

    clearances_um: tuple[float, ...] = tuple(float(c) for c in np.arange(0.0, 150.1, 5.0))
    windows: int = 4
    settle_s: float = 0.3
    seed: int = 20240613
    fine_step_um: float = 0.5
    nuisances: tuple[Nuisance, ...] = NUISANCES
    gain_prior: float | None = GAIN_PRIOR
    width_offsets_mm: tuple[float, ...] = WIDTH_OFFSETS_MM


EXACT_RIG = CalibrationSettings(nuisances=(), gain_prior=0.0, width_offsets_mm=(0.0,))
"""The settings of a rig taken as exactly the model: no nuisances, the gain known, the stated spall
width only (the estimator before issue 11). Only for a self-consistency check: on a real rig it
states a wrong clearance with a tight interval."""


CURVE_SOURCES: tuple[str, ...] = (*SIMULATION_SOURCES, "analysis/diagnostics.py",
                                   "analysis/calibration.py")
"""Source files (relative to the package) a curve depends on: all of them enter its key."""


@functools.lru_cache(maxsize=4)
def source_hash(sources: tuple[str, ...] = CURVE_SOURCES) -> str:
    """Hash of the package's ``sources`` (paths relative to it, default :data:`CURVE_SOURCES`)
    and of the NumPy, SciPy and numba versions."""
    import numba
    import scipy

    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for name in sources:
        digest.update(name.encode())
        digest.update((package / name).read_bytes())
    for module in (np, scipy, numba):
        digest.update(f"{module.__name__}=={module.__version__}".encode())
    return digest.hexdigest()[:16]


def calibration_key(point: OperatingPoint, condition: str,
                    settings: CalibrationSettings) -> str:
    """A stable hex key of everything a curve depends on."""
    return _key({"format": CALIBRATION_FORMAT, "condition": condition, "point": asdict(point),
                 "settings": asdict(settings)})


def _key(parts: Mapping[str, Any]) -> str:
    """A stable hex key of ``parts`` (dataclasses as :func:`~dataclasses.asdict`) and of the
    code (:func:`source_hash`)."""
    text = json.dumps(_jsonable({**parts, "code": source_hash()}), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)
    return value


def indicator_vector(features: Mapping[str, float]) -> np.ndarray:
    """The inverted indicators of a window, ``rms`` as its natural logarithm."""
    out = np.array([features[name] for name in CLEARANCE_INDICATORS], dtype=float)
    out[0] = math.log(max(out[0], 1e-300))
    return out


def _inverses(cov: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray],
                                         tuple[np.ndarray, np.ndarray]]:
    """Inverses and log-determinants (relative to their smallest) of covariances (..., k, k),
    in full and gain-free (``log(rms)`` left out)."""
    free = cov[..., 1:, 1:]
    logdets = [np.linalg.slogdet(c)[1] for c in (cov, free)]
    return ((np.linalg.inv(cov), np.linalg.inv(free)),
            (logdets[0] - logdets[0].min(), logdets[1] - logdets[1].min()))


def _weights(slope: np.ndarray, cov: np.ndarray, gain_free: bool) -> dict[str, float]:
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


def _cost(r: np.ndarray, inverses: tuple[np.ndarray, np.ndarray],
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
        nuisances: their names (:attr:`Nuisance.name` and ``+`` or ``-``: stepped up or down).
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
        inverses, logdets = _inverses(cov)
        slope = np.gradient(self.fine_mean, self.fine_um, axis=0)
        set_ = object.__setattr__
        set_(self, "_inv", inverses)
        set_(self, "_logdet", logdets)
        set_(self, "weights", _weights(slope, cov, not self.gain_known))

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
        """One curve holds no spall width (as a healthy bearing's :class:`Surface`)."""
        return np.array([math.nan])

    def cost(self, features: Mapping[str, float], gain_free: bool = False
             ) -> tuple[np.ndarray, np.ndarray]:
        """At every fine-grid clearance: chi2 of the window under the marginal covariance, and
        the same plus the covariance's log-determinant (relative to its smallest), the deviance
        the estimate minimises. ``gain_free``: without ``log(rms)``, the gain unbounded."""
        r = indicator_vector(features)[None, :] - self.fine_mean
        return _cost(r, self._inv, self._logdet, gain_free)

    def save(self, path: Path) -> None:
        """Write the curve to ``path`` (npz) atomically: a reader never sees half a file."""
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp.npz")
        np.savez(tmp, condition=self.condition, clearances_um=self.clearances_um,
                 mean=self.mean, std=self.std, corr=self.corr, fine_um=self.fine_um,
                 fine_mean=self.fine_mean, fine_std=self.fine_std, fine_jac=self.fine_jac,
                 nuisances=json.dumps(list(self.nuisances)), gain_sigma=self.gain_sigma)
        os.replace(tmp, path)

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


BASELINE_FORMAT = 1


@functools.lru_cache(maxsize=64)
def baseline_point_key(point: OperatingPoint) -> str:
    """A key of what a baseline depends on besides itself: the operating point (its stated spall
    width aside: the baseline finds its own) and the model code (:func:`source_hash`).
    Remembered: a monitor asks for it every window, and hashing costs 0.1 ms."""
    return _key({"point": asdict(replace(point, defect_width_mm=0.0))})


WIDTH_SHRINK_MM = 0.1
"""How far below a baseline's spall width a later window's may be estimated, mm: a spall does not
shrink (the tolerance is the width grid's resolution twice)."""


@dataclass(frozen=True)
class Baseline:
    """A window of the rig at a known clearance (:meth:`Surface.baseline`), which later windows
    are estimated relative to.

    Attributes:
        offset: the baseline's indicators minus the model's at its clearance and spall width
            (:data:`CLEARANCE_INDICATORS`, ``log(rms)`` first): what the rig adds, the gain's
            ``log`` included, carried to every clearance.
        scatter: covariance of ``offset`` (the window scatter, and the clearance's uncertainty
            along the curve's slope).
        jac: the nuisance columns at the baseline (k, p): the rig's departure moves the
            indicators by ``J(c) - jac`` more at clearance ``c`` than at the baseline, which a
            window's covariance holds, each nuisance at its prior.
        nuisances: their names (:attr:`Curve.nuisances`).
        condition: the curves the baseline was fitted on.
        clearance_um, clearance_sd_um: its clearance, um, and that value's standard deviation.
        width_mm: its spall width, mm (NaN when healthy).
        reduced_cost: how well the model explains it, gain-free (chi2 / (k - 1)).
        point_key: :func:`baseline_point_key` of the operating point it was taken at (``""``:
            not stated); a window at another point (the spall width aside), or judged by other
            model code, is estimated without it.
    """

    offset: np.ndarray
    scatter: np.ndarray
    jac: np.ndarray
    nuisances: tuple[str, ...]
    condition: str
    clearance_um: float
    clearance_sd_um: float
    width_mm: float
    reduced_cost: float
    point_key: str = ""

    def applies_at(self, point: OperatingPoint) -> bool:
        """Whether a window at ``point`` may be estimated relative to this baseline."""
        return not self.point_key or self.point_key == baseline_point_key(point)

    def to_json(self) -> str:
        """The baseline as JSON (:meth:`from_json` reads it), e.g. to keep it across restarts."""
        return json.dumps({"format": BASELINE_FORMAT, "offset": self.offset.tolist(),
                           "scatter": self.scatter.tolist(), "jac": self.jac.tolist(),
                           "nuisances": list(self.nuisances), "condition": self.condition,
                           "clearance_um": self.clearance_um,
                           "clearance_sd_um": self.clearance_sd_um,
                           "width_mm": self.width_mm if math.isfinite(self.width_mm) else None,
                           "reduced_cost": self.reduced_cost, "point_key": self.point_key})

    def save(self, path: Path) -> None:
        """Write :meth:`to_json` to ``path`` atomically: a reader never sees half a file."""
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
        tmp.write_text(self.to_json() + "\n")
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> "Baseline":
        """Read a baseline written by :meth:`save`.

        Raises:
            OSError: for a file that cannot be read; ValueError: for one that is no baseline
                (naming the file).
        """
        try:
            return cls.from_json(path.read_text())
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None

    @classmethod
    def from_json(cls, text: str) -> "Baseline":
        """Read :meth:`to_json`'s text.

        Raises:
            ValueError: for anything else (one line).
        """
        try:
            d = json.loads(text)
            if d.get("format") != BASELINE_FORMAT:
                raise ValueError(f"format {d.get('format')!r}, expected {BASELINE_FORMAT}")
            k = len(CLEARANCE_INDICATORS)
            offset, scatter = np.asarray(d["offset"], float), np.asarray(d["scatter"], float)
            jac, nuisances = np.asarray(d["jac"], float), tuple(str(n) for n in d["nuisances"])
            if offset.shape != (k,) or scatter.shape != (k, k) or \
                    jac.shape != (k, len(nuisances)):
                raise ValueError("offset, scatter or jac of the wrong shape")
            width = math.nan if d["width_mm"] is None else float(d["width_mm"])
            out = cls(offset, scatter, jac, nuisances, str(d["condition"]),
                      float(d["clearance_um"]), float(d["clearance_sd_um"]), width,
                      float(d["reduced_cost"]), str(d["point_key"]))
        except (KeyError, TypeError, AttributeError, json.JSONDecodeError) as exc:
            raise ValueError(f"not a baseline ({type(exc).__name__}: {exc})") from None
        if not (np.all(np.isfinite(offset)) and np.all(np.isfinite(scatter))
                and np.all(np.isfinite(jac))):
            raise ValueError("not a baseline (non-finite values)")
        return out

    def describe(self) -> str:
        """One line: clearance, condition, spall width, level ratio."""
        sd = f" +/- {self.clearance_sd_um:.1f}" if self.clearance_sd_um else ""
        width = f", spall {self.width_mm:.2f} mm" if math.isfinite(self.width_mm) else ""
        return (f"{self.clearance_um:g}{sd} um, {self.condition}{width}, level x"
                f"{self.level_ratio:.3g} of the model's")

    @property
    def level_ratio(self) -> float:
        """The record's RMS over the model's at the baseline: the sensor gain, times what the
        rig's other departures do to the level."""
        return math.exp(float(self.offset[0]))

    def columns(self, names: tuple[str, ...]) -> np.ndarray:
        """:attr:`jac` in the order of ``names`` (a column the baseline lacks: zero)."""
        index = {name: i for i, name in enumerate(self.nuisances)}
        out = np.zeros((self.jac.shape[0], len(names)))
        for j, name in enumerate(names):
            if name in index:
                out[:, j] = self.jac[:, index[name]]
        return out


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
        self._inv, self._logdet = _inverses(cov)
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
            return _cost(r, self._inv, self._logdet, gain_free)
        _, inverses, logdets, _ = self._relative_to(baseline)
        chi2, deviance = _cost(r - baseline.offset, inverses, logdets, gain_free)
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
            self._given = (baseline, *_inverses(cov), _weights(slope, cov, False))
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


def simulate_windows(point: OperatingPoint, condition: str, settings: CalibrationSettings,
                     windows: int | None = None) -> np.ndarray:
    """Indicator vectors (clearances, windows, k) from one batch simulation (``windows``:
    default the settings')."""
    from ..physics.batch import simulate_batch

    windows = settings.windows if windows is None else windows
    models = [make_model(point.bearing, point.operating(condition, c), point.structure)
              for c in settings.clearances_um]
    duration = point.window_s * windows
    signals = simulate_batch(models, duration, point.fs_hz, settle_s=settings.settle_s,
                             noise_rms=point.noise_rms, seed=settings.seed)[:, point.channel]
    n_win = int(round(point.window_s * point.fs_hz))
    out = np.empty((len(models), windows, len(CLEARANCE_INDICATORS)))
    for i, x in enumerate(signals):
        for j in range(windows):
            out[i, j] = indicator_vector(window_indicators(x[j * n_win: (j + 1) * n_win],
                                                           point.fs_hz, point.config))
    return out


def make_curve(point: OperatingPoint, condition: str, settings: CalibrationSettings) -> Curve:
    """Simulate a curve: the nominal runs, then one stepped run per nuisance (see the module
    docstring)."""
    windows = simulate_windows(point, condition, settings)
    head = min(NUISANCE_WINDOWS, settings.windows)
    base = windows[:, :head].mean(axis=1)
    columns, names = [], []
    for n in settings.nuisances:
        for up in (True, False):
            stepped = n.stepped(point, up)
            if stepped != point:
                columns.append((simulate_windows(stepped, condition, settings, head)
                                .mean(axis=1) - base) / n.sigmas)
                names.append(f"{n.name}{'+' if up else '-'}")
    jac = np.stack(columns, axis=2) if columns else None
    return Curve.from_windows(condition, settings.clearances_um, windows, settings.fine_step_um,
                              jac, tuple(names), math.nan if settings.gain_prior is None
                              else math.log1p(settings.gain_prior) / 2)


def window_indicators(x: np.ndarray, fs_hz: float,
                      config: dg.DiagnosticsConfig) -> dict[str, float]:
    """The indicators of one window, as :func:`~bearing_ros.analysis.diagnostics.analyze`
    computes them."""
    return dg.indicators(dg.Moments.of(x), dg.amplitude_spectrum(x, fs_hz, config.segment_s),
                         config.centroid_band_hz)


def record_indicators(x: np.ndarray, fs_hz: float, window_s: float,
                      config: dg.DiagnosticsConfig) -> dict[str, float]:
    """Indicators of a record as the calibration sees them: the mean over back-to-back windows
    of ``window_s`` (``rms`` averaged as its logarithm)."""
    n = int(round(window_s * fs_hz))
    vectors = np.array([indicator_vector(window_indicators(x[i:i + n], fs_hz, config))
                        for i in range(0, x.size - n + 1, n)])
    mean = vectors.mean(axis=0)
    out = dict(zip(CLEARANCE_INDICATORS, (float(v) for v in mean)))
    out["rms"] = math.exp(mean[0])
    return out


RECENT_KEYS = 256
"""Most (operating point, condition) -> key entries a :class:`Calibrator` remembers (hashing the
key costs more than a monitor update may spend)."""


class Calibrator:
    """Curves on demand, kept in a store; thread-safe.

    Args:
        settings: how curves are made.
        store: where curves are kept (:class:`~bearing_ros.analysis.store.MemoryStore` by
            default; a :class:`~bearing_ros.analysis.store.DiskStore` shares them between
            processes and runs).
    """

    def __init__(self, settings: CalibrationSettings = CalibrationSettings(),
                 store: CurveStore | None = None) -> None:
        self.settings = settings
        self.store = MemoryStore() if store is None else store
        self._keys: OrderedDict[tuple[OperatingPoint, str, bool], str] = OrderedDict()
        self._surfaces: OrderedDict[tuple[OperatingPoint, str], Surface] = OrderedDict()
        self._lock = threading.Lock()
        self.simulations = 0
        """Curves simulated by this calibrator (not found in its store)."""

    def key(self, point: OperatingPoint, condition: str, bare: bool = False) -> str:
        """:func:`calibration_key` of a curve (``bare``: without nuisance columns), remembered for
        the last :data:`RECENT_KEYS`."""
        item = (point, condition, bare)
        key = self._keys.get(item)
        if key is None:
            key = calibration_key(point, condition, self._settings(bare))
            self._keys[item] = key
            if len(self._keys) > RECENT_KEYS:
                self._keys.popitem(last=False)
        else:
            self._keys.move_to_end(item)
        return key

    def _settings(self, bare: bool) -> CalibrationSettings:
        return replace(self.settings, nuisances=()) if bare else self.settings

    def cached(self, point: OperatingPoint, condition: str, bare: bool = False) -> Curve | None:
        """The curve if the store has it, without simulating."""
        with self._lock:
            return self.store.get(self.key(point, condition, bare))

    def curve(self, point: OperatingPoint, condition: str, bare: bool = False) -> Curve:
        """The curve, simulated on the first request for this point and condition (``bare``:
        without the nuisances' stepped runs).

        The store's lock for the key is held while simulating, so processes sharing a disk store
        simulate a curve once: the others wait and read it.
        """
        with self._lock:
            key = self.key(point, condition, bare)
            curve = self.store.get(key)
            if curve is not None:
                return curve
            with self.store.lock(key):
                curve = self.store.get(key)  # made by another process meanwhile?
                if curve is None:
                    curve = make_curve(point, condition, self._settings(bare))
                    self.simulations += 1
                    self.store.put(key, curve)
            return curve

    def widths_mm(self, point: OperatingPoint, condition: str) -> list[float]:
        """The spall widths of ``condition``'s surface, mm (none for a healthy bearing)."""
        if condition == "normal":
            return []
        stated = point.defect_width_mm
        return sorted(w for w in (round(stated + d, 9) for d in self.settings.width_offsets_mm)
                      if w >= MIN_WIDTH_MM and LIMITS["defect_width_mm"].contains(w))

    def surface(self, point: OperatingPoint, condition: str) -> Surface:
        """The :class:`Surface` of a point and condition: the stated width's curve with its
        nuisance columns and the other widths' bare curves, each from the store (simulated on
        first need); the last :data:`RECENT_KEYS` surfaces are kept."""
        item = (point, condition)
        surface = self._surfaces.get(item)
        if surface is not None:
            return surface
        stated = self.curve(point, condition)
        widths = self.widths_mm(point, condition)
        curves = [stated if w == point.defect_width_mm else
                  self.curve(replace(point, defect_width_mm=w), condition, bare=True)
                  for w in widths]
        surface = Surface(widths or [math.nan], curves or [stated], stated)
        with self._lock:
            self._surfaces[item] = surface
            if len(self._surfaces) > RECENT_KEYS:
                self._surfaces.popitem(last=False)
        return surface

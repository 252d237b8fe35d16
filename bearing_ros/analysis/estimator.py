"""The clearance estimate, the ISO class and the health level of an analysed window.

Pure NumPy, no ROS. Clearances are in micrometres; curves come from
:mod:`bearing_ros.analysis.calibration`.

**Inversion.** A window's indicators ``f`` give, at every clearance ``c`` of the fine grid and
every spall width ``w`` of the :class:`~bearing_ros.analysis.calibration.Surface` (a fault; one
curve for a healthy bearing), the residual ``r = f - mu(c, w)`` and the cost
``chi2 = r^T S^-1 r`` under the marginal covariance ``S(c, w)``: the windows' scatter and
correlation plus the nuisance columns (load, housing and contact damping, housing mass: what the
rig may be off in, :mod:`bearing_ros.analysis.calibration`), so indicators enter weighted by how
well they track clearance against everything else that moves them, and correlated ones are not
counted twice. The estimate minimises the deviance ``chi2 + log det S``; the clearance interval
holds every clearance, and the width interval every width, with a deviance within ``3.84 s`` of
the minimum at some value of the other (the 95 % profile-likelihood bound of one parameter),
where ``s = max(1, chi2_min / (k - 1))`` widens it when the model explains the window worse than
its own scatter (k indicators). Beyond a reduced cost of :data:`FIT_LIMIT` no clearance is
consistent with the window and none is given.

**The sensor gain.** By default it is unknown (:data:`~bearing_ros.analysis.calibration.
GAIN_PRIOR` None): the clearance comes from the gain-free indicators (kurtosis, crest factor,
spectral entropy and centroid; ``log(rms)`` left out of the marginal), which a gain error changes
only through the signal-to-noise ratio. With a prior (``CalibrationSettings.gain_prior``, e.g.
0.1 for +/-10 %) ``log(rms)`` enters with the gain's variance added, and the estimate is kept
only where it lies inside the gain-free interval (else the gain-free one is given, with a note).
:attr:`~bearing_ros.analysis.calibration.Curve.weights` (the report's ``weights``) gives each
indicator's share of the Fisher information under the marginal variance.

**A baseline** (:func:`fit_baseline`): a window of this rig at a known clearance (measured, or
assumed from its ISO class with the class's spread) tells what the model does not: the offset of
its indicators from the model's at that clearance and spall width, the gain's ``log`` in
``log(rms)`` included. A later window of the same condition is inverted with that offset added
to every clearance (the rig's departure taken as constant), ``log(rms)`` included, under the
window's scatter plus the offset's plus what the nuisances may do to the *change* from the
baseline's clearance (``J(c) - J(c_b)`` at their priors); its spall width may not be more than
:data:`~bearing_ros.analysis.calibration.WIDTH_SHRINK_MM` below the baseline's (a spall does not
shrink). The estimate is kept only where it lies inside the interval without the baseline, else
none is given: where the rig departs from the model in ways a constant offset does not carry
(several quantities off at once), the two disagree, and no answer is better than a tight wrong
one. A window of another condition than the baseline's is estimated without it.

**Fault.** The envelope lines decide the fault
(:func:`~bearing_ros.analysis.decision.decide`). One physical effect needs the model: a
healthy bearing with clearance vibrates at the ball-pass frequency (varying compliance), and in this
model each ball entering the load zone excites the structural resonances, so a healthy simulated
bearing shows BPFO lines in its envelope spectrum. An ``outer`` call (or ``unknown`` leaning to
outer) is therefore kept only when the healthy model does not explain the window: it is turned into
``none`` when the normal-condition curve describes it (gain-free reduced cost at most
:data:`HEALTHY_FIT_LIMIT`) and fits better than the outer-race surface, both judged without
``log(rms)``: the lines are ratios to their background and the fits gain-free, so a sensor gain
error reaches the fault call only through the signal-to-noise ratio (tested: x0.5 and x2 give
the same call). Inner-race and ball lines cannot come from varying compliance
and are never overridden.

**Health rules** (:func:`health_level`):

- ``ERROR``: an outer or inner race fault with confidence >= :data:`HIGH_CONFIDENCE`, or the
  clearance estimate beyond the largest C5 clearance of the bearing's bore.
- ``WARN``: any other fault call (a race fault with lower confidence, ``ball``, ``unknown``), or
  the clearance estimate above the upper limit of the nominal class (CN).
- ``OK``: otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ..defaults import WINDOW_S
from ..limits import LIMITS, shown
from ..physics.bearing import Bearing, clearance_classes, clearance_table, get_bearing
from ..physics.model import Operating, Structure
from .diagnostics import Analysis, analyze
from .diagnostics_config import DiagnosticsConfig
from .calibration import (CLEARANCE_INDICATORS, Baseline, Calibrator, Curve,
                          OperatingPoint, Surface, baseline_point_key, record_indicators)

FIT_LIMIT = 4.0
"""Largest reduced cost (chi2_min / k under the marginal covariance, nuisances included) at which
a clearance is consistent with the window: about the 99.9 % quantile of chi2 with k - 1 = 4
degrees of freedom (18.5), over k. Beyond it no clearance is reported: the rig departs from the
model by more than the priors allow (a gain far off, a real rig the model was not built for)."""

HEALTHY_FIT_LIMIT = FIT_LIMIT
"""Largest gain-free reduced cost at which the healthy curve may explain an ``outer`` call
(varying compliance): the healthy model must be consistent with the window. It was 25 before the
nuisances were marginalised (the healthy model then fitted the CWRU records at 230-460); under
the marginal covariance the CWRU outer-race record 130 fits the healthy curve at less than 25,
and 25 turned its call into ``none``."""

POOR_FIT = 2.0
"""Reduced cost above which the report notes that the interval was widened."""

HIGH_CONFIDENCE = 0.8
"""Fault confidence from which a race fault is an ERROR."""

NOMINAL_CLASS = "CN"
"""The ISO class a new bearing is assumed to have."""

HEALTH_LEVELS: tuple[str, ...] = ("OK", "WARN", "ERROR")

CONDITION_OF_FAULT = {"none": "normal", "outer": "outer", "inner": "inner"}
"""The fault calls the model has curves for, and those curves' condition (a clearance is
estimated, and a baseline may be taken, only for these)."""

REPORT_FIELDS: tuple[str, ...] = ("fault", "fault_confidence", "clearance_um", "clearance_um_low",
                                  "clearance_um_high", "iso_class", "health", "features",
                                  "spall_width_mm", "spall_width_mm_low", "spall_width_mm_high",
                                  "weights", "inputs")
"""Keys of :meth:`HealthReport.to_dict`, in order (the ``analyze --json`` object and the monitor's
diagnostic values); the feature keys are :func:`~bearing_ros.analysis.diagnostics.feature_names`."""


@dataclass(frozen=True)
class ClearanceEstimate:
    """A clearance with its interval, um, and how well the curve explains the window.

    Attributes:
        clearance_um, low_um, high_um: estimate and interval.
        reduced_cost: chi2_min / k (about 1 when the model explains the window).
        at_edge: the estimate sits at the end of the calibrated range (the truth may lie beyond).
        width_mm, width_low_mm, width_high_mm: the spall width estimated with it and its
            interval, mm (NaN for a healthy bearing).
        weights: the indicators' weights of the curve inverted.
    """

    clearance_um: float
    low_um: float
    high_um: float
    reduced_cost: float
    at_edge: bool
    width_mm: float = math.nan
    width_low_mm: float = math.nan
    width_high_mm: float = math.nan
    weights: dict[str, float] = field(default_factory=dict)


PROFILE_DELTA = 3.84
"""chi2 increase that bounds the interval: the 95 % quantile of chi2 with one degree of freedom."""


def estimate_clearance(features: Mapping[str, float], curve: Curve | Surface,
                       gain_free: bool = False, baseline: Baseline | None = None
                       ) -> ClearanceEstimate:
    """Invert one window's indicators on a curve or a surface (clearance x spall width; see the
    module docstring); ``gain_free``: without ``log(rms)``, so that no gain error changes the
    result; ``baseline``: relative to it (:func:`fit_baseline`; surfaces only)."""
    if baseline is None:
        cost, weights = curve.cost(features, gain_free), curve.weights
    elif isinstance(curve, Surface):
        cost = curve.cost(features, gain_free, baseline)
        weights = curve.weights_given(baseline)
    else:
        raise TypeError("a baseline needs a Surface")
    chi2, deviance = (np.atleast_2d(a) for a in cost)
    j, i = np.unravel_index(int(np.argmin(deviance)), deviance.shape)
    k = len(CLEARANCE_INDICATORS) - gain_free
    best = float(chi2[j, i])
    scale = max(1.0, best / (k - 1))
    inside = deviance <= deviance[j, i] + PROFILE_DELTA * scale
    c, w = curve.fine_um, curve.widths_mm
    cs, ws = np.flatnonzero(inside.any(axis=0)), np.flatnonzero(inside.any(axis=1))
    return ClearanceEstimate(float(c[i]), float(c[cs[0]]), float(c[cs[-1]]), best / k,
                             i in (0, c.size - 1), float(w[j]), float(w[ws[0]]),
                             float(w[ws[-1]]), dict(weights))


# --- the report -----------------------------------------------------------------------------------

def iso_class(clearance_um: float, bearing: Bearing, low_um: float | None = None,
              high_um: float | None = None) -> str:
    """The ISO 5753-1 class(es) of a clearance, joined by ``/`` where classes overlap; given its
    interval ``[low_um, high_um]``, every class the interval reaches, as ``A/B`` for two and
    ``A to B`` for more (``below C2 to beyond C5``: the interval says nothing of the class)."""
    if not math.isfinite(clearance_um):
        return "unknown"
    if low_um is None or high_um is None or not (math.isfinite(low_um)
                                                  and math.isfinite(high_um)):
        return "/".join(clearance_classes(clearance_um, bearing.bore))
    table = clearance_table(bearing.bore)
    order = ["below C2", *table, "beyond C5"]
    reached = set(clearance_classes(low_um, bearing.bore)) \
        | set(clearance_classes(high_um, bearing.bore)) \
        | {c for c, (lo, hi) in table.items() if lo <= high_um and hi >= low_um}
    names = [c for c in order if c in reached]
    return "/".join(names) if len(names) <= 2 else f"{names[0]} to {names[-1]}"


def health_level(fault: str, confidence: float, clearance_um: float,
                 bearing: Bearing) -> tuple[str, list[str]]:
    """OK / WARN / ERROR and the reasons, by the rules of the module docstring."""
    reasons: list[str] = []
    level = 0
    table = clearance_table(bearing.bore)
    if fault in ("outer", "inner"):
        strong = confidence >= HIGH_CONFIDENCE
        level = max(level, 2 if strong else 1)
        reasons.append(f"{fault} race fault (confidence {confidence:.2f})")
    elif fault in ("ball", "unknown"):
        level = max(level, 1)
        reasons.append(f"fault {fault} (confidence {confidence:.2f})")
    if math.isfinite(clearance_um):
        top = max(high for _, high in table.values())
        if clearance_um > top:
            level = 2
            reasons.append(f"clearance {clearance_um:.1f} um beyond C5 (> {top:g} um)")
        elif NOMINAL_CLASS in table and clearance_um > table[NOMINAL_CLASS][1]:
            level = max(level, 1)
            reasons.append(f"clearance {clearance_um:.1f} um above {NOMINAL_CLASS} "
                           f"(> {table[NOMINAL_CLASS][1]:g} um)")
    return HEALTH_LEVELS[level], reasons


@dataclass(frozen=True)
class HealthReport:
    """What the monitor says about one window.

    Attributes:
        fault: none / outer / inner / ball / unknown.
        fault_confidence: 0-1.
        clearance_um, clearance_um_low, clearance_um_high: estimate and interval, um (NaN when no
            model covers the fault: ball, unknown).
        iso_class: the classes the clearance interval reaches (:func:`iso_class`), e.g.
            ``CN/C3``, ``C3 to C5``, ``beyond C5``, ``unknown``.
        health: OK / WARN / ERROR.
        features: indicators and lines (:func:`~bearing_ros.analysis.diagnostics.feature_names`).
        envelope_freqs_hz, envelope_amplitude: squared envelope spectrum (signal units squared).
        line_fault: the call from the lines alone, before the varying-compliance check.
        reasons: why the health level is what it is.
        model_fit: reduced cost of the clearance fit (NaN without a fit).
        end_sample: stream index one past the window's last sample (rolling), or the record length.
        spall_width_mm, spall_width_mm_low, spall_width_mm_high: the spall width estimated with
            the clearance and its interval, mm (NaN without a clearance or a spall).
        weights: each inverted indicator's weight in the clearance estimate (share of the Fisher
            information, nuisances included; empty without a fit).
        baseline: this window taken as a baseline (:func:`fit_baseline`; None otherwise).
        inputs: the input check of the window (:func:`~bearing_ros.analysis.decision.
            input_check`): ``ok``, ``speed not measured`` or ``contradicted: <reason>`` (then
            no clearance is given).
    """

    fault: str
    fault_confidence: float
    clearance_um: float
    clearance_um_low: float
    clearance_um_high: float
    iso_class: str
    health: str
    features: dict[str, float]
    envelope_freqs_hz: np.ndarray
    envelope_amplitude: np.ndarray
    line_fault: str = ""
    reasons: tuple[str, ...] = ()
    model_fit: float = math.nan
    end_sample: int = 0
    spall_width_mm: float = math.nan
    spall_width_mm_low: float = math.nan
    spall_width_mm_high: float = math.nan
    weights: dict[str, float] = field(default_factory=dict)
    baseline: Baseline | None = None
    inputs: str = "ok"

    def to_dict(self) -> dict[str, Any]:
        """The :data:`REPORT_FIELDS` as plain JSON values (NaN becomes ``None``)."""
        def clean(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        out: dict[str, Any] = {name: getattr(self, name) for name in REPORT_FIELDS}
        for name in ("fault_confidence", "clearance_um", "clearance_um_low", "clearance_um_high",
                     "spall_width_mm", "spall_width_mm_low", "spall_width_mm_high"):
            out[name] = clean(out[name])
        out["features"] = {k: clean(v) for k, v in self.features.items()}
        return out


def assess(analysis: Analysis, point: OperatingPoint, calibrator: Calibrator,
           clearance_features: Mapping[str, float] | None = None,
           end_sample: int = 0, use_model: bool = True,
           baseline: Baseline | None = None) -> HealthReport:
    """Fault, clearance, ISO class and health of an analysed window.

    Args:
        analysis: :func:`diagnostics.analyze` of the window (signal in m/s^2).
        point: the operating point the window was taken at.
        calibrator: where the curves come from.
        clearance_features: indicators to invert instead of the analysis' own (e.g. the mean
            over the calibration-length windows of a longer record).
        end_sample: carried into the report.
        use_model: False for the lines alone: no calibration, no varying-compliance check, no
            clearance (for a machine the model does not describe). An order-tracked window
            (:attr:`~bearing_ros.analysis.diagnostics.Analysis.order_tracked`) is judged so too.
        baseline: a window of this rig at a known clearance (:func:`fit_baseline`): the
            clearance relative to it (see the module docstring); the fault call is made without
            it, as always.
    """
    decision = analysis.decision
    features = clearance_features or analysis.features
    fault, confidence = decision.fault, decision.confidence
    notes: list[str] = []
    unknown = ClearanceEstimate(math.nan, math.nan, math.nan, math.nan, False)
    if decision.contradicted:  # the stated sample rate or speed is not the signal's
        level, reasons = health_level(fault, confidence, math.nan, point.bearing)
        return _report(analysis, fault, confidence, unknown, level,
                       reasons + [f"inputs {decision.inputs}: no clearance"], point, end_sample)
    if not use_model or analysis.order_tracked:
        level, reasons = health_level(fault, confidence, math.nan, point.bearing)
        why = ("the speed varies in the window: fault lines over shaft angle (orders), no "
               "clearance (the curves hold at one speed)" if analysis.order_tracked
               else "fault lines only (no model)")
        return _report(analysis, fault, confidence, unknown, level, reasons + [why], point,
                       end_sample)

    def fit(condition: str, gain_free: bool = False,
            given: Baseline | None = None) -> ClearanceEstimate:
        try:
            return estimate_clearance(features, calibrator.surface(point, condition), gain_free,
                                      given)
        except (RuntimeError, ValueError) as exc:  # e.g. no static equilibrium at this point
            if not gain_free:
                notes.append(f"no {condition} calibration: {exc}")
            return unknown

    def agrees(est: ClearanceEstimate, free: ClearanceEstimate) -> bool:
        """``est`` lies inside the gain-free interval ``free`` (or there is none)."""
        return free.low_um <= est.clearance_um <= free.high_um or not math.isfinite(free.low_um)

    def gain_checked(condition: str, free: ClearanceEstimate) -> ClearanceEstimate:
        """The estimate with ``log(rms)`` (the gain within its prior) where it agrees with the
        gain-free one, else (and when the gain is unknown) the gain-free one; given a baseline,
        the estimate relative to it, kept only inside the interval without it."""
        if baseline is not None and not baseline.applies_at(point):
            notes.append("the baseline was taken at another operating point (or with other "
                         "model code): clearance without it")
        elif baseline is not None and baseline.condition != condition:
            notes.append(f"the baseline is {baseline.condition}, this window {condition}: "
                         "clearance without it")
        elif baseline is not None:
            est = fit(condition, given=baseline)
            if agrees(est, free):
                return est
            notes.append(f"relative to the baseline {est.clearance_um:g} um, outside the "
                         f"interval without it [{free.low_um:g}, {free.high_um:g}] um (the rig "
                         "changed, or departs from the model more than the baseline shows): no "
                         "clearance given")
            return replace(unknown, reduced_cost=est.reduced_cost)
        if calibrator.settings.gain_prior is None:
            return free
        est = fit(condition)
        if agrees(est, free):
            return est
        notes.append("the signal level disagrees with the other indicators (a sensor gain "
                     "outside its prior?): clearance from the gain-free indicators")
        return free

    condition = CONDITION_OF_FAULT.get(fault)
    if decision.family == "outer":  # an outer call, or unknown leaning to outer
        # judged without log(rms): no gain error can change the fault call
        healthy, faulty = fit("normal", True), fit("outer", True)
        if healthy.reduced_cost <= HEALTHY_FIT_LIMIT and \
                healthy.reduced_cost < faulty.reduced_cost:
            fault, condition = "none", "normal"
            confidence = faulty.reduced_cost / (faulty.reduced_cost + healthy.reduced_cost)
            notes.append("ball-pass lines explained by varying compliance")
            est = gain_checked("normal", healthy)
        else:
            est = gain_checked("outer", faulty) if fault == "outer" else unknown
    else:
        est = unknown if condition is None else gain_checked(condition, fit(condition, True))
    if est.reduced_cost > FIT_LIMIT:
        notes.append(f"no clearance is consistent with this window (reduced cost "
                     f"{est.reduced_cost:.3g}, best clearance {est.clearance_um:g} um): "
                     "no clearance given")
        est = replace(unknown, reduced_cost=est.reduced_cost)
    elif est.reduced_cost > POOR_FIT:
        notes.append(f"the model explains this window poorly (reduced cost "
                     f"{est.reduced_cost:.3g}): interval widened")
    level, reasons = health_level(fault, confidence, est.clearance_um, point.bearing)
    reasons += notes
    if est.at_edge:
        reasons.append("clearance at the edge of the calibrated range")
    return _report(analysis, fault, confidence, est, level, reasons, point, end_sample)


def _report(analysis: Analysis, fault: str, confidence: float, est: ClearanceEstimate,
            level: str, reasons: list[str], point: OperatingPoint,
            end_sample: int) -> HealthReport:
    return HealthReport(
        fault=fault, fault_confidence=float(confidence), clearance_um=est.clearance_um,
        clearance_um_low=est.low_um, clearance_um_high=est.high_um,
        iso_class=iso_class(est.clearance_um, point.bearing, est.low_um, est.high_um),
        health=level,
        features=dict(analysis.features), envelope_freqs_hz=analysis.envelope.freqs_hz,
        envelope_amplitude=analysis.envelope.amplitude, line_fault=analysis.decision.fault,
        reasons=tuple(reasons), model_fit=est.reduced_cost, end_sample=end_sample,
        spall_width_mm=est.width_mm, spall_width_mm_low=est.width_low_mm,
        spall_width_mm_high=est.width_high_mm, weights=est.weights,
        inputs=analysis.decision.inputs)


def fit_baseline(report: HealthReport, features: Mapping[str, float], point: OperatingPoint,
                 calibrator: Calibrator, clearance_um: float,
                 clearance_sd_um: float = 0.0) -> Baseline:
    """A baseline from a window of known clearance (see
    :meth:`~bearing_ros.analysis.calibration.Surface.baseline`): ``report`` is the window's own
    assessment (its fault call picks the curves), ``features`` its clearance indicators.

    Raises:
        ValueError: a baseline whose fault the model does not describe (ball, unknown, no
            model), a clearance outside the calibrated range, or a baseline the model cannot
            explain at its clearance (reduced cost beyond :data:`FIT_LIMIT`), in one line.
    """
    condition = CONDITION_OF_FAULT.get(report.fault)
    if condition is None or not report.weights:
        raise ValueError(f"a baseline must be healthy or have a race fault the model describes; "
                         f"this one was judged {report.fault} "
                         f"({'; '.join(report.reasons) or 'no model fit'})")
    check_baseline_clearance(clearance_um, clearance_sd_um)
    base = replace(calibrator.surface(point, condition).baseline(features, clearance_um,
                                                                 clearance_sd_um),
                   point_key=baseline_point_key(point))
    if base.reduced_cost > FIT_LIMIT:
        raise ValueError(f"the model does not explain the baseline at {clearance_um:g} um "
                         f"({condition}; reduced cost {base.reduced_cost:.3g} > {FIT_LIMIT:g}): "
                         "is its clearance right?")
    return base


def check_baseline_clearance(clearance_um: float, clearance_sd_um: float) -> None:
    """Raise ValueError (one line) unless both are finite and non-negative and no more than
    a clearance may be (:data:`~bearing_ros.limits.LIMITS`), so that a value no model takes is
    refused when it is given, not at the window it marks."""
    if not (math.isfinite(clearance_um) and clearance_um >= 0
            and math.isfinite(clearance_sd_um) and clearance_sd_um >= 0):
        raise ValueError(f"baseline clearance {clearance_um:g} +/- {clearance_sd_um:g} um: "
                         "finite non-negative values needed")
    limit = LIMITS["clearance_um"]
    if not (limit.contains(clearance_um) and limit.contains(clearance_sd_um)):
        raise ValueError(f"baseline clearance {clearance_um:g} +/- {clearance_sd_um:g} um: "
                         f"each must lie in {limit.interval()}")


def class_clearance(iso_class: str, bearing: Bearing) -> tuple[float, float]:
    """Clearance and its standard deviation, um, assumed from an ISO 5753-1 class: the middle of
    the class's range and the spread of a uniform distribution over it.

    Raises:
        ValueError: for a class the bearing's bore row does not hold.
    """
    table = clearance_table(bearing.bore)
    if iso_class not in table:
        raise ValueError(f"no ISO class {shown(iso_class)} for the {bearing.name}; classes: "
                         + ", ".join(table))
    low, high = table[iso_class]
    return (low + high) / 2, (high - low) / math.sqrt(12.0)


def baseline_clearance(text: str, bearing: Bearing | None
                       ) -> tuple[float, float, str] | None:
    """A baseline's clearance as a person gives it: a number (um, measured: sd 0) or an ISO
    class of ``bearing`` (:func:`class_clearance`); returns (clearance, sd, source), or None for
    ``""``.

    Raises:
        ValueError: for anything else, a negative or non-finite number, or a class without a
            bearing (one line).
    """
    text = text.strip()
    if not text:
        return None
    try:
        value = float(text)
    except ValueError:
        if bearing is None:
            raise ValueError(f"baseline {shown(text)}: an ISO class needs the bearing, not known "
                             "yet (no stream metadata)") from None
        clearance, sd = class_clearance(text, bearing)
        return clearance, sd, f"ISO class {text} assumed"
    check_baseline_clearance(value, 0.0)
    return value, 0.0, "measured"


def assess_record(x: np.ndarray, fs_hz: float, bearing: Bearing | str, rpm: float,
                  load_n: float = Operating.load_n, *, window_s: float = WINDOW_S,
                  channel: int = 1, noise_rms: float = 0.0,
                  defect_width_mm: float = Operating.defect_width_mm,
                  defect_depth_mm: float = Operating.defect_depth_mm,
                  config: DiagnosticsConfig = DiagnosticsConfig(),
                  calibrator: Calibrator | None = None,
                  use_model: bool = True,
                  shaft_hz: np.ndarray | None = None,
                  structure: Structure = Structure(),
                  baseline: Baseline | None = None,
                  baseline_clearance_um: float | None = None,
                  baseline_clearance_sd_um: float = 0.0
                  ) -> tuple[Analysis, HealthReport]:
    """Fault and clearance of a whole record of one channel, m/s^2.

    The fault lines come from the whole record (finest resolution); the clearance from the
    indicators averaged over windows of ``window_s`` (shortened to the record when it is
    shorter), the length the calibration uses. ``use_model``: see :func:`assess`;
    ``calibrator`` defaults to a memory-only one made for this call; ``structure`` is the rig
    the curves assume. ``shaft_hz``: the record's speed channel, rev/s per sample
    (:func:`~bearing_ros.analysis.diagnostics.analyze`: the order domain when it varies).
    ``baseline``: estimate relative to it (:func:`fit_baseline`). ``baseline_clearance_um``:
    this record is the baseline: the report is its own (no baseline), and
    :func:`fit_baseline` at that clearance (+/- ``baseline_clearance_sd_um``) is attached as
    :attr:`HealthReport.baseline`.

    Raises:
        ValueError: for a bad signal or bad operating values, or a baseline that cannot be one
            (one line).
    """
    if isinstance(bearing, str):
        bearing = get_bearing(bearing)
    calibrator = Calibrator() if calibrator is None else calibrator
    analysis = analyze(x, fs_hz, bearing, rpm, config, shaft_hz=shaft_hz)
    point = OperatingPoint(bearing, rpm, load_n, fs_hz, defect_width_mm, defect_depth_mm,
                           noise_rms, channel, min(window_s, x.size / fs_hz), structure,
                           config=config)
    features = record_indicators(x, fs_hz, point.window_s, config)
    report = assess(analysis, point, calibrator, features, end_sample=x.size,
                    use_model=use_model, baseline=baseline)
    if baseline_clearance_um is not None:
        report = replace(report, baseline=fit_baseline(report, features, point, calibrator,
                                                  baseline_clearance_um,
                                                  baseline_clearance_sd_um))
    return analysis, report

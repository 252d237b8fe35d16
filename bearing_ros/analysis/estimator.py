"""The clearance estimate, the ISO class and the health level of an analysed window.

Pure NumPy, no ROS. Clearances are in micrometres; the mixtures come from
:mod:`bearing_ros.analysis.calibration`.

**Inversion.** A window's (or a record's mean of ``n`` windows') indicators are judged by the
mixture over the bank's rig draws at the window's operating point
(:class:`~bearing_ros.analysis.calibration.Mixture`: from the calibration surface, or a bank
simulated at that point): the clearance is the posterior median, the interval the union of the
central 95 % and the 95 % profile over the draws, and no clearance is given when no draw of the
rig prior explains the window (best chi2 beyond the settings' ``guard``, reduced cost beyond
:data:`FIT_LIMIT`). The sensor gain is a coordinate of the draws, so ``log(rms)`` takes part. The
spall width of a fault is the draws' posterior mean. ``weights`` (the report's) gives each
indicator's share of the Fisher information of the draws' mean curve near the estimate.

**A baseline** (:func:`fit_baseline`): a window of this rig at a known clearance (measured, or
assumed from its ISO class with the class's spread) weights the draws by how well each explains
it (:class:`~bearing_ros.analysis.calibration.Baseline`); every later window, at any speed,
load and condition, is judged with those weights. Where the weighted answer falls outside the
interval without the baseline the rig has changed, or departs from the model more than the
baseline shows: the answer without it is given, with a note (widened, never a tight wrong one).

**Fault.** The envelope lines decide the fault
(:func:`~bearing_ros.analysis.decision.decide`). One physical effect needs the model: a
healthy bearing with clearance vibrates at the ball-pass frequency (varying compliance), and in this
model each ball entering the load zone excites the structural resonances, so a healthy simulated
bearing shows BPFO lines in its envelope spectrum. An ``outer`` call (or ``unknown`` leaning to
outer) is therefore kept only when the healthy model does not explain the window: it is turned into
``none`` when the normal-condition mixture describes it (gain-free reduced cost at most
:data:`HEALTHY_FIT_LIMIT`) and fits better than the outer-race one, both judged without
``log(rms)``: the lines are ratios to their background and the fits gain-free, so a sensor gain
error reaches the fault call only through the signal-to-noise ratio. Inner-race and ball lines
cannot come from varying compliance and are never overridden.

**Health** (:mod:`~bearing_ros.analysis.health_rules`): the window's level and ISO class by
the rules there; the clearance's level follows its interval, not the point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from ..defaults import WINDOW_S
from ..limits import LIMITS, shown
from ..physics.bearing import Bearing, clearance_table, get_bearing
from ..physics.model import Operating, Structure
from .diagnostics import Analysis, analyze
from .diagnostics_config import DiagnosticsConfig
from .health_rules import health_level, iso_class
from .calibration import (BANKED_CONDITIONS, Baseline, Calibrator, Judgement, Mixture,
                          OperatingPoint, baseline_from, draws_key, indicator_vector,
                          record_windows)

FIT_LIMIT = 3.0
"""Largest reduced cost (best chi2 / k) at which a window is judged: the default guard (chi2
15 over k = 5 indicators; research issue 22: 96.2 % honest, 98.3 % answered over 288 off-model
cases, against 95.1 % at 30). Beyond it no draw of the rig prior explains the window (a rig the
model was not built for) and no clearance is reported."""

HEALTHY_FIT_LIMIT = FIT_LIMIT
"""Largest gain-free reduced cost at which the healthy mixture may explain an ``outer`` call
(varying compliance): the healthy model must be consistent with the window."""

POOR_FIT = 2.0
"""Reduced cost above which the report notes that the model explains the window poorly."""

CONDITION_OF_FAULT = {"none": "normal", **{c: c for c in BANKED_CONDITIONS if c != "normal"}}
"""The fault calls the model has banks for, and those banks' condition (a clearance is
estimated only for these)."""
BASELINE_FAULTS = ("none", "outer", "inner")
"""The calls a baseline may be taken at: healthy or a race fault (what the carry bench
measured; a ball fault's baseline is not)."""

REPORT_FIELDS: tuple[str, ...] = ("fault", "fault_confidence", "clearance_um", "clearance_um_low",
                                  "clearance_um_high", "iso_class", "health", "features",
                                  "spall_width_mm", "spall_width_mm_low", "spall_width_mm_high",
                                  "weights", "inputs")
"""Keys of :meth:`HealthReport.to_dict`, in order (the ``analyze --json`` object and the monitor's
diagnostic values); the feature keys are :func:`~bearing_ros.analysis.diagnostics.feature_names`."""


@dataclass(frozen=True)
class ClearanceEstimate:
    """A clearance with its interval, um, and how well the model explains the window.

    Attributes:
        clearance_um, low_um, high_um: estimate and interval (NaN estimate: none given).
        reduced_cost: best chi2 / k (about 1 when a draw explains the window).
        at_edge: the interval reaches the end of the calibrated range (the truth may lie
            beyond).
        width_mm, width_low_mm, width_high_mm: the spall width estimated with it and its
            interval, mm (NaN for a healthy bearing).
        weights: the indicators' weights near the estimate.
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


def from_judgement(j: Judgement, mixture: Mixture) -> ClearanceEstimate:
    """The estimate of a :class:`~bearing_ros.analysis.calibration.Judgement`."""
    return ClearanceEstimate(j.clearance_um, j.low_um, j.high_um, j.reduced_cost,
                             j.high_um >= mixture.fine_um[-1], j.width_mm, j.width_low_mm,
                             j.width_high_mm, mixture.weights_at(j.clearance_um))


def estimate_clearance(features: Mapping[str, float] | np.ndarray, mixture: Mixture,
                       baseline: Baseline | None = None) -> ClearanceEstimate:
    """Judge one window's (or a record's mean) indicators by ``mixture`` (see the module
    docstring); ``baseline``: with its draws' weights."""
    f = features if isinstance(features, np.ndarray) else indicator_vector(dict(features))
    return from_judgement(mixture.judge(f, None if baseline is None else baseline.weights),
                          mixture)


# --- the report -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class HealthReport:
    """What the monitor says about one window.

    Attributes:
        fault: none / outer / inner / ball / unknown.
        fault_confidence: 0-1.
        clearance_um, clearance_um_low, clearance_um_high: estimate and interval, um (NaN when no
            model covers the fault: unknown).
        iso_class: the classes the clearance interval reaches
            (:func:`~bearing_ros.analysis.health_rules.iso_class`), e.g. ``CN/C3``, ``C3 to C5``,
            ``beyond C5``, ``unknown``.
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
           clearance_vector: np.ndarray | None = None, n_windows: int = 1,
           end_sample: int = 0, use_model: bool = True,
           baseline: Baseline | None = None, straddles: bool = False) -> HealthReport:
    """Fault, clearance, ISO class and health of an analysed window.

    Args:
        analysis: :func:`diagnostics.analyze` of the window (signal in m/s^2).
        point: the operating point the window was taken at.
        calibrator: where the mixtures come from.
        clearance_vector, n_windows: indicators to judge instead of the analysis' own, the mean
            of ``n_windows`` windows (:func:`~bearing_ros.analysis.calibration.record_windows`:
            a longer record's).
        end_sample: carried into the report.
        use_model: False for the lines alone: no calibration, no varying-compliance check, no
            clearance (for a machine the model does not describe). An order-tracked window
            (:attr:`~bearing_ros.analysis.diagnostics.Analysis.order_tracked`) is judged so too.
        baseline: the draws' weights a window of this rig at a known clearance gave
            (:func:`fit_baseline`; see the module docstring); the fault call is made without
            it, as always.
        straddles: the window holds samples from before a change of the operating point (no
            clearance: it holds two points).
    """
    decision = analysis.decision
    f = indicator_vector(analysis.features) if clearance_vector is None else clearance_vector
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
               "clearance (the banks hold at one speed)" if analysis.order_tracked
               else "fault lines only (no model)")
        return _report(analysis, fault, confidence, unknown, level, reasons + [why], point,
                       end_sample)

    def mixture(condition: str, gain_free: bool = False) -> Mixture | None:
        try:
            return calibrator.mixture(point, condition, n_windows, gain_free)
        except (RuntimeError, ValueError) as exc:  # e.g. no static equilibrium at this point
            if not gain_free:
                notes.append(f"no {condition} calibration: {exc}")
            return None

    def judged(condition: str) -> ClearanceEstimate:
        """The clearance of ``condition``, with the baseline's weights where they carry."""
        m = mixture(condition)
        if m is None:
            return unknown
        free = from_judgement(m.judge(f), m)
        if baseline is None:
            return free
        if not baseline.applies_at(point, calibrator.settings):
            notes.append("the baseline was taken on another rig, sensor or model version: "
                         "clearance without it")
            return free
        est = from_judgement(m.judge(f, baseline.weights), m)
        if not math.isfinite(free.clearance_um) or \
                free.low_um <= est.clearance_um <= free.high_um:
            return est
        notes.append(f"with the baseline {est.clearance_um:g} um, outside the interval without "
                     f"it [{free.low_um:g}, {free.high_um:g}] um (the rig changed, or departs "
                     "from the model more than the baseline shows): clearance without it")
        return free

    def gain_free_cost(condition: str) -> float:
        m = mixture(condition, gain_free=True)
        return math.inf if m is None else m.best_chi2(f) / m.k

    condition = CONDITION_OF_FAULT.get(fault)
    if decision.family == "outer":  # an outer call, or unknown leaning to outer
        # judged without log(rms): no gain error can change the fault call
        healthy, faulty = gain_free_cost("normal"), gain_free_cost("outer")
        if healthy <= HEALTHY_FIT_LIMIT and healthy < faulty:
            fault, condition = "none", "normal"
            confidence = faulty / (faulty + healthy) if math.isfinite(faulty) else 1.0
            notes.append("ball-pass lines explained by varying compliance")
    if straddles and condition is not None:
        notes.append("the window spans a change of the operating point: no clearance")
        est = unknown
    else:
        est = unknown if condition is None else judged(condition)
    if condition is not None and not math.isfinite(est.clearance_um) \
            and math.isfinite(est.reduced_cost):
        notes.append(f"no clearance is consistent with this window (reduced cost "
                     f"{est.reduced_cost:.3g} > {FIT_LIMIT:g}: no rig of the prior explains "
                     "it): no clearance given")
        est = replace(unknown, reduced_cost=est.reduced_cost)
    elif est.reduced_cost > POOR_FIT:
        notes.append(f"the model explains this window poorly (reduced cost "
                     f"{est.reduced_cost:.3g})")
    level, reasons = health_level(fault, confidence, est.clearance_um, point.bearing,
                                  est.low_um, est.high_um)
    reasons += notes
    if est.at_edge and math.isfinite(est.clearance_um):
        reasons.append("clearance interval reaches the end of the calibrated range")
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


def fit_baseline(report: HealthReport, features: Mapping[str, float] | np.ndarray,
                 point: OperatingPoint, calibrator: Calibrator, clearance_um: float,
                 clearance_sd_um: float = 0.0, n_windows: int = 1) -> Baseline:
    """A baseline from a window (or a record's mean of ``n_windows``) of known clearance: the
    posterior over the bank's draws (:func:`~bearing_ros.analysis.calibration.baseline_from`);
    ``report`` is the window's own assessment (its fault call picks the condition).

    Raises:
        ValueError: a baseline that is neither healthy nor a race fault (ball, unknown, no
            model), a clearance outside the calibrated range, or a baseline no draw explains at
            its clearance (reduced cost beyond :data:`FIT_LIMIT`), in one line.
    """
    condition = CONDITION_OF_FAULT.get(report.fault)
    if report.fault not in BASELINE_FAULTS or not report.weights:
        raise ValueError(f"a baseline must be healthy or have a race fault the model describes; "
                         f"this one was judged {report.fault} "
                         f"({'; '.join(report.reasons) or 'no model fit'})")
    check_baseline_clearance(clearance_um, clearance_sd_um)
    f = features if isinstance(features, np.ndarray) else indicator_vector(dict(features))
    base = baseline_from(calibrator.mixture(point, condition, n_windows), f, clearance_um,
                         clearance_sd_um, draws_key(point, calibrator.settings))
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
    windows = record_windows(x, fs_hz, point.window_s, config)
    vector, n = windows.mean(axis=0), len(windows)
    report = assess(analysis, point, calibrator, vector, n, end_sample=x.size,
                    use_model=use_model, baseline=baseline)
    if baseline_clearance_um is not None:
        report = replace(report, baseline=fit_baseline(report, vector, point, calibrator,
                                                  baseline_clearance_um,
                                                  baseline_clearance_sd_um, n))
    return analysis, report

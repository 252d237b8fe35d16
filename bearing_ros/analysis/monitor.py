"""The rolling monitor: a stream of one channel in, a health report per hop out.

Pure NumPy/SciPy, no ROS: :class:`RollingMonitor` joins :class:`~bearing_ros.analysis.
rolling.RollingAnalyzer` (the window's analysis) and :func:`~bearing_ros.analysis.estimator.
assess` (fault, clearance, health).

What a push gives is returned, not kept: :meth:`RollingMonitor.push` returns :class:`Reports`, the
reports of the hops it completed and what came of a baseline mark (a change when set, a notice
when the model refused it).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from ..defaults import HOP_S, WINDOW_S
from ..physics.bearing import Bearing, get_bearing
from ..physics.model import Operating, Structure
from .diagnostics import Analysis
from .diagnostics_config import DiagnosticsConfig
from .calibration import Baseline, Calibrator, OperatingPoint
from .calibration.rate import RateMatch
from .estimator import HealthReport, assess, check_baseline_clearance, fit_baseline
from .rolling import RollingAnalyzer


@dataclass
class Reports:
    """What one :meth:`RollingMonitor.push` gave.

    Attributes:
        reports: the report of every hop completed, in order.
        changes: one line per baseline set (for the caller to log as information).
        notices: one line per baseline the model refused (for the caller to log as a warning).
        baseline_taken: whether the last baseline mark judged was taken (None: none judged).
    """

    reports: list[HealthReport] = field(default_factory=list)
    changes: list[str] = field(default_factory=list)
    notices: list[str] = field(default_factory=list)
    baseline_taken: bool | None = None


class RollingMonitor:
    """The monitor's core: a stream of one channel in, a :class:`HealthReport` per hop out.

    Args:
        fs_hz: sample rate, Hz.
        bearing: geometry or catalogue name.
        rpm, load_n: operating point (nominal speed; the measured one is refined per window).
        window_s, hop_s: analysis window and update interval, s.
        channel: which axis the samples are (0 X, 1 Y), for the calibration.
        noise_rms: sensor noise, m/s^2, simulated into the calibration.
        defect_width_mm, defect_depth_mm: assumed spall size for the fault curves.
        config: analysis settings.
        calibrator: mixture source (default: a :class:`~bearing_ros.analysis.calibration.
            Calibrator` of this monitor's own, with a memory store and no surface).
        structure: the rig the curves assume.
        use_model: False for the fault lines alone (see :func:`assess`).

    :meth:`push` never raises for a valid chunk: a window whose assessment fails (no
    calibration possible at this operating point) still gets a report with the fault call, a
    NaN clearance and the reason.

    Attributes:
        baseline: the window later ones are estimated relative to
            (:func:`~bearing_ros.analysis.estimator.fit_baseline`; None: none), set by
            :meth:`mark_baseline` or directly.
    """

    def __init__(self, fs_hz: float, bearing: Bearing | str, rpm: float,
                 load_n: float = Operating.load_n, window_s: float = WINDOW_S,
                 hop_s: float = HOP_S,
                 *, channel: int = 1, noise_rms: float = 0.0,
                 defect_width_mm: float = Operating.defect_width_mm,
                 defect_depth_mm: float = Operating.defect_depth_mm,
                 config: DiagnosticsConfig = DiagnosticsConfig(),
                 calibrator: Calibrator | None = None, use_model: bool = True,
                 structure: Structure = Structure()) -> None:
        self.bearing = get_bearing(bearing) if isinstance(bearing, str) else bearing
        self.use_model = use_model
        self.analyzer = RollingAnalyzer(fs_hz, self.bearing, rpm, window_s=window_s,
                                        hop_s=hop_s, config=config)
        self.analyzer.keep_windows = True  # a stream faster than the surface: resampled
        self.calibrator = Calibrator() if calibrator is None else calibrator
        self._point = OperatingPoint(self.bearing, rpm, load_n, fs_hz, defect_width_mm,
                                     defect_depth_mm, noise_rms, channel, window_s,
                                     structure, config=self.analyzer.config)
        self.baseline: Baseline | None = None
        self._mark: tuple[float, float, str] | None = None
        self._changed_at = 0  # stream index of the last change of operating point
        self._match: tuple[OperatingPoint | None, RateMatch | None] = (None, None)

    def mark_baseline(self, clearance_um: float, clearance_sd_um: float = 0.0,
                      source: str = "") -> None:
        """Take the next complete window as the baseline, at ``clearance_um`` +/-
        ``clearance_sd_um`` (``source``: where that value comes from, for the report). If the
        model refuses that window, the baseline in force stays (and the push's :class:`Reports`
        say why).

        Raises:
            ValueError: for a clearance that is not a finite non-negative number.
        """
        check_baseline_clearance(clearance_um, clearance_sd_um)
        self._mark = (float(clearance_um), float(clearance_sd_um), source)

    @property
    def marked(self) -> tuple[float, float, str] | None:
        """The pending mark (clearance, its sd, source), if the next window is to be the
        baseline."""
        return self._mark

    def drop_baseline(self) -> None:
        """No baseline from now on (and none pending)."""
        self.baseline, self._mark = None, None

    @property
    def point(self) -> OperatingPoint:
        """The operating point the curves are taken at."""
        return self._point

    def set_operating(self, **changes: float) -> None:
        """Change ``rpm``, ``load_n``, ``noise_rms``, ``defect_width_mm`` or ``defect_depth_mm``.

        A new speed restarts the window; the others apply at once, and the windows that still
        hold samples from before the change get no clearance (they hold two operating points):
        the first window wholly after it is judged at the new point, from the surface when it
        covers the point (no calibration, no gap). Raises :class:`ValueError` (and changes
        nothing) for an unknown name or a bad value.
        """
        allowed = {"rpm", "load_n", "noise_rms", "defect_width_mm", "defect_depth_mm"}
        unknown = set(changes) - allowed
        if unknown:
            raise ValueError(f"cannot change {', '.join(sorted(unknown))}; "
                             f"changeable: {', '.join(sorted(allowed))}")
        point = replace(self._point, **{k: float(v) for k, v in changes.items()})
        self.analyzer.set_speed(point.rpm)
        if point != self._point:
            self._changed_at = self.analyzer.position
        self._point = point

    def prepare(self, conditions: Sequence[str] = ("normal", "outer", "inner")) -> None:
        """Make the mixtures of the current point now (they are otherwise made on first need)."""
        for condition in conditions:
            self.calibrator.mixture(self._point, condition)
            if condition in ("normal", "outer"):  # the varying-compliance check's
                self.calibrator.mixture(self._point, condition, gain_free=True)

    def push(self, samples: np.ndarray, *, first_sample: int | None = None,
             fs_hz: float | None = None, shaft_hz: np.ndarray | None = None
             ) -> Reports:
        """Feed samples (1-D, m/s^2) and, where known, their shaft speed (rev/s); the reports of
        every hop completed. See :meth:`rolling.RollingAnalyzer.push` for gaps, sample-rate
        changes and the speed."""
        analyses = self.analyzer.push(samples, first_sample=first_sample, fs_hz=fs_hz,
                                      shaft_hz=shaft_hz)
        if fs_hz is not None and fs_hz != self._point.fs_hz:
            self._point = replace(self._point, fs_hz=float(fs_hz), config=self.analyzer.config)
        out = Reports()
        window = self.analyzer.window_samples
        windows, self.analyzer.windows = self.analyzer.windows, []
        match = self._rate_match() if self.use_model else None
        for a, samples in zip(analyses, windows):
            mark, self._mark = self._mark, None
            vector = None if match is None else match.vector(samples)
            report = assess(a, self._point if match is None else match.point, self.calibrator,
                            vector,
                            end_sample=a.end_sample, use_model=self.use_model,
                            baseline=None if mark else self.baseline,
                            straddles=a.end_sample - window < self._changed_at)
            out.reports.append(report if mark is None
                               else self._take_baseline(
                                   a, report, *mark, out,
                                   None if match is None else (match.point, vector)))
        return out

    def _rate_match(self) -> RateMatch | None:
        """The point's :class:`~bearing_ros.analysis.calibration.rate.RateMatch` (a stream
        faster than the surface), remembered while the point holds."""
        if self._match[0] != self._point:
            self._match = (self._point, self.calibrator.rate_match(self._point))
        return self._match[1]

    def _take_baseline(self, analysis: Analysis, report: HealthReport, clearance_um: float,
                       clearance_sd_um: float, source: str, out: Reports,
                       matched: tuple[OperatingPoint, np.ndarray] | None = None
                       ) -> HealthReport:
        point, features = matched or (self._point, analysis.features)
        try:
            self.baseline = fit_baseline(report, features, point, self.calibrator,
                                         clearance_um, clearance_sd_um)
        except ValueError as exc:
            line = f"baseline refused, the one in force kept: {exc}"
            out.notices.append(line)
            out.baseline_taken = False
        else:
            line = f"baseline set ({source or 'stated'}): {self.baseline.describe()}"
            report = replace(report, baseline=self.baseline)
            out.changes.append(line)
            out.baseline_taken = True
        return replace(report, reasons=(*report.reasons, line))

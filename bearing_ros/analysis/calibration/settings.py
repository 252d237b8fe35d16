"""What a curve is made for and how: the operating point, the nuisances, the settings.

:class:`OperatingPoint` (bearing, speed, load, sample rate, spall size, sensor noise, channel,
window, rig, indicator settings), :class:`Nuisance` and the default :data:`NUISANCES`,
:class:`CalibrationSettings` (clearance grid, windows, seed, nuisances, gain prior, spall widths)
and :data:`EXACT_RIG`; :data:`CLEARANCE_INDICATORS`, the indicators every curve holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...defaults import WINDOW_S
from ...limits import LIMITS
from ...physics.bearing import Bearing
from ...physics.model import Operating, Structure
from ..diagnostics_config import DiagnosticsConfig

CLEARANCE_INDICATORS: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "entropy",
                                         "centroid_hz")
"""Indicators the clearance estimate inverts (``rms`` enters as ``log(rms)``).

The paper study (``bearing-ros sweep``, :func:`bearing_ros.study.sweep.indicator_ranking`) ranks
peak, RMS and the envelope fault lines highest for defective bearings. Peak is RMS times crest
factor, both inverted here; the envelope line amplitudes are left out because the demodulation band
the kurtogram picks changes between neighbouring clearances and with it their scale. How much each
indicator counts is measured again at every operating point: the Fisher information of its
calibration curve (:attr:`.curve.Curve.weights`)."""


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
    window_s: float = WINDOW_S
    structure: Structure = Structure()
    config: DiagnosticsConfig = DiagnosticsConfig()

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
        width_offsets_mm: the spall widths of a fault's :class:`~.surface.Surface`, around the
            stated one.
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

"""What a bank is made for and how: the operating point and the settings.

:class:`OperatingPoint` (bearing, speed, load, sample rate, spall size, sensor noise, channel,
window, rig, indicator settings), :class:`CalibrationSettings` (clearance nodes, windows, seed,
the rig prior and its draws, the mixture's kernel and guard); :data:`CLEARANCE_INDICATORS`, the
indicators every bank holds.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ...defaults import WINDOW_S
from ...physics.bearing import Bearing
from ...physics.model import Operating, Structure
from ..diagnostics_config import DiagnosticsConfig
from .prior import DRAW_SEED, DRAWS, PRIOR, Coordinate, draw_rigs

BANKED_CONDITIONS: tuple[str, ...] = ("normal", "outer", "inner", "ball")
"""The conditions the calibration makes banks for: a window called one of them gets a clearance
(the estimator), and a surface holds them by default (``bearing-ros calibrate``). Ball faults
since 2026-12-24: on the carry bench's 96 ball cases carried from a healthy baseline, 96.9 %
honest and 97.9 % answered (docs/monitor.md)."""

CLEARANCE_INDICATORS: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "entropy",
                                         "centroid_hz")
"""Indicators the clearance estimate inverts (``rms`` enters as ``log(rms)``).

The paper study (``bearing-ros sweep``, :func:`bearing_ros.study.sweep.indicator_ranking`) ranks
peak, RMS and the envelope fault lines highest for defective bearings. Peak is RMS times crest
factor, both inverted here; the envelope line amplitudes are left out because the demodulation band
the kurtogram picks changes between neighbouring clearances and with it their scale. How much each
indicator counts is measured again at every operating point: the Fisher information of its
calibration (:meth:`.bank.Mixture.weights_at`)."""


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


BUILD_SETTINGS = ("clearances_um", "windows", "settle_s", "seed", "prior", "draws", "draw_seed")
"""The :class:`CalibrationSettings` fields a bank is made with (the kernel, guard and estimate
grid only judge: changing them reuses every bank)."""


@dataclass(frozen=True)
class CalibrationSettings:
    """How a bank is made and judged.

    Attributes:
        clearances_um: the clearance nodes, um (ascending; 10 um apart: the mixture takes the
            two neighbours of a clearance between them).
        windows: windows per record, back to back (they must not overlap: overlapping windows
            share their noise and would understate the scatter).
        settle_s: simulated time discarded before the first window, s.
        seed: integrator and noise seed of the bank's records.
        fine_step_um: spacing of the clearance grid the estimate is given on, um.
        prior: what the rig may be off in (:data:`~.prior.PRIOR`).
        draws, draw_seed: the bank's rig draws (:func:`~.prior.draw_rigs`).
        kernel: the kernel around each draw, in units of the draws' spread.
        guard: the largest best-component chi2 at which a record is judged (5 indicators).
    """

    clearances_um: tuple[float, ...] = tuple(float(c) for c in np.arange(0.0, 150.1, 10.0))
    windows: int = 2
    settle_s: float = 0.3
    seed: int = 20240613
    fine_step_um: float = 1.0
    prior: tuple[Coordinate, ...] = PRIOR
    draws: int = DRAWS
    draw_seed: int = DRAW_SEED
    kernel: float = 0.6
    guard: float = 15.0

    def __post_init__(self) -> None:
        if self.windows < 2:
            raise ValueError(f"windows must be at least 2 (their scatter), got {self.windows}")
        if self.draws < 2:
            raise ValueError(f"draws must be at least 2, got {self.draws}")

    def rig_draws(self, structure: Structure) -> np.ndarray:
        """The bank's draws (M, D) for the stated ``structure``."""
        return draw_rigs(self.prior, self.draws, self.draw_seed, structure)

    def widths_mm(self, draws: np.ndarray) -> np.ndarray | None:
        """Each draw's spall width (M,), or None when the width is no coordinate."""
        names = [c.name for c in self.prior]
        if "defect_width_mm" not in names:
            return None
        c = self.prior[names.index("defect_width_mm")]
        column = draws[:, names.index("defect_width_mm")]
        return column * Operating().defect_width_mm if c.relative else column

    def build_signature(self) -> dict:
        """The :data:`BUILD_SETTINGS` (what a bank is made with), as a dict."""
        values = asdict(self)
        return {name: values[name] for name in BUILD_SETTINGS}

    @property
    def fine_um(self) -> np.ndarray:
        """The clearance grid of the estimate, um."""
        c = self.clearances_um
        return np.round(np.arange(c[0], c[-1] + 1e-9, self.fine_step_um), 9)


EXACT_RIG = CalibrationSettings(prior=(), draws=2)
"""The settings of a rig taken as exactly the model: no prior (every draw the stated rig, the
stated spall width). Only for a self-consistency check: on a real rig it states a wrong
clearance with a tight interval."""

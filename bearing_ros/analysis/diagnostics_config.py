"""The settings of the diagnostics: :class:`DiagnosticsConfig`, shared by the spectra, the line
search, the fault decision, :func:`~bearing_ros.analysis.diagnostics.analyze` and the rolling
analyzer.

Lengths in s, frequencies and bands in Hz, tolerances relative (dimensionless), ratios
dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..defaults import SEGMENT_S


@dataclass(frozen=True)
class DiagnosticsConfig:
    """Settings of the analysis (defaults are the ones the tests and the benchmark use).

    Attributes:
        segment_s: Welch segment length, s (resolution 1/segment_s Hz).
        centroid_band_hz: band of the spectral centroid and the spectral entropy, Hz; ``None``
            for 0 .. fs/2. The low band tracks clearance best (prior work).
        band_hz: fixed demodulation band, Hz; ``None`` chooses it with the kurtogram (guarded).
        resonance_band_hz: the guard's default band, Hz; ``None`` for
            :func:`~bearing_ros.analysis.kurtogram.default_resonance_band`.
        kurtogram_level: deepest kurtogram level.
        tolerance: half-width of the first line search, relative to the nominal frequency.
        fine_tolerance: half-width of the second search around the speed-refined position.
        mains_hz: mains fundamentals whose harmonics are never bearing lines; ``()`` to disable.
        mains_tolerance: relative half-width of a masked mains harmonic.
        background_width: half-width of the background window around a line, relative.
        detect_ratio: ratio of a family's fundamental to background that counts as a line.
        detect_depth: least depth (:attr:`~bearing_ros.analysis.lines.Line.depth`: amplitude
            over the envelope's mean) of a family's fundamental that counts as a fault: the
            impacts of a spall carry a good share of the demodulated band's power (depth 1-2),
            the ball-pass modulation every loaded bearing shows only a little of it (see
            :func:`~bearing_ros.analysis.decision.decide_fault`).
        confirm_ratio: ratio a second harmonic or a sideband needs to confirm a fault.
        dominance: how many times the best family's evidence must exceed the next one's.
    """

    segment_s: float = SEGMENT_S
    centroid_band_hz: tuple[float, float] | None = (0.0, 2000.0)
    band_hz: tuple[float, float] | None = None
    resonance_band_hz: tuple[float, float] | None = None
    kurtogram_level: int = 6
    tolerance: float = 0.015
    fine_tolerance: float = 0.005
    mains_hz: tuple[float, ...] = (50.0, 60.0)
    mains_tolerance: float = 0.002
    background_width: float = 0.1
    detect_ratio: float = 6.0
    detect_depth: float = 0.5
    confirm_ratio: float = 3.0
    dominance: float = 3.0

    def __post_init__(self) -> None:
        checks = (
            (self.segment_s > 0, "segment_s must be positive"),
            (0 < self.fine_tolerance <= self.tolerance < 0.2,
             "need 0 < fine_tolerance <= tolerance < 0.2"),
            (0 <= self.mains_tolerance < 0.05, "mains_tolerance must lie in [0, 0.05)"),
            (0 < self.background_width < 0.5, "background_width must lie in (0, 0.5)"),
            (1 <= self.kurtogram_level <= 10, "kurtogram_level must lie in [1, 10]"),
            (self.detect_ratio > 1 and self.confirm_ratio > 1 and self.dominance >= 1,
             "detect_ratio and confirm_ratio must exceed 1, dominance must be >= 1"),
            (self.detect_depth >= 0, "detect_depth must be >= 0"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(f"diagnostics config: {message}")
        for name in ("centroid_band_hz", "band_hz", "resonance_band_hz"):
            band = getattr(self, name)
            if band is not None and not (len(band) == 2 and 0 <= band[0] < band[1]):
                raise ValueError(f"diagnostics config: {name} must be (low, high) with "
                                 f"0 <= low < high, got {band}")

"""The settings of the diagnostics: :class:`DiagnosticsConfig`, shared by the spectra, the comb
search, the fault decision, :func:`~bearing_ros.analysis.diagnostics.analyze` and the rolling
analyzer.

Lengths in s, frequencies and bands in Hz, speed ranges relative (dimensionless), probabilities
and depths dimensionless. Each constant's origin is given with it (research r20, table 3.5);
the constants of the families' lines are module constants of
:mod:`~bearing_ros.analysis.lines` and :mod:`~bearing_ros.analysis.evidence`.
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
        band_hz: fixed demodulation band, Hz; ``None`` searches the kurtogram's bands.
        resonance_band_hz: the default resonance band searched with them, Hz; ``None`` for
            :func:`~bearing_ros.analysis.kurtogram.default_resonance_band`.
        bands: how many kurtogram cells (those of largest spectral kurtosis) are searched with
            the resonance band (chosen on the real records: 1, 3, 6 and all compared).
        mains_hz: mains fundamentals whose harmonics are never bearing lines; ``()`` to disable.
        mains_tolerance: relative half-width of a masked mains harmonic.
        speed_search: half-width of the shaft-speed search around the stated speed, relative
            (issue 20's default, 5 %).
        family_slip: half-width of each family's search around its kinematic frequency at the
            measured shaft speed, relative (the real records' lines sit -0.4..+0.6 % off).
        alpha: false-alarm probability of one judgement that a comb stands out, after the
            Bonferroni factors (stated, not tuned).
        impact_depth: depth (line amplitude over the band's mean squared envelope) of a
            family's fundamental group that counts as impacts (chosen on CWRU: the deepest
            standing-out race comb without that fault is 0.47, the shallowest detected race
            fault 0.59; left-out-rig check in research r20 section 5).
        depth_ratio: how much deeper one fault's impacts must be than every other's to win
            (chosen on the real records: 1.51-2.5 where two impact families stand out).
        dominance_decades: how much more significant (log10) a fault must be to win where the
            depths do not decide (convention: ten times less likely).
    """

    segment_s: float = SEGMENT_S
    centroid_band_hz: tuple[float, float] | None = (0.0, 2000.0)
    band_hz: tuple[float, float] | None = None
    resonance_band_hz: tuple[float, float] | None = None
    bands: int = 3
    mains_hz: tuple[float, ...] = (50.0, 60.0)
    mains_tolerance: float = 0.002
    speed_search: float = 0.05
    family_slip: float = 0.015
    alpha: float = 1e-3
    impact_depth: float = 0.5
    depth_ratio: float = 1.5
    dominance_decades: float = 1.0

    def __post_init__(self) -> None:
        checks = (
            (self.segment_s > 0, "segment_s must be positive"),
            (self.bands >= 1, "bands must be >= 1"),
            (0 <= self.mains_tolerance < 0.05, "mains_tolerance must lie in [0, 0.05)"),
            (0 < self.speed_search < 0.3, "speed_search must lie in (0, 0.3)"),
            (0 < self.family_slip < 0.1, "family_slip must lie in (0, 0.1)"),
            (0 < self.alpha < 1, "alpha must lie in (0, 1)"),
            (self.impact_depth >= 0, "impact_depth must be >= 0"),
            (self.depth_ratio >= 1 and self.dominance_decades >= 0,
             "depth_ratio must be >= 1 and dominance_decades >= 0"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(f"diagnostics config: {message}")
        for name in ("centroid_band_hz", "band_hz", "resonance_band_hz"):
            band = getattr(self, name)
            if band is not None and not (len(band) == 2 and 0 <= band[0] < band[1]):
                raise ValueError(f"diagnostics config: {name} must be (low, high) with "
                                 f"0 <= low < high, got {band}")

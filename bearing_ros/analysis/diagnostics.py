"""The analysis of one window of one channel: :func:`analyze`, its result :class:`Analysis` and
the keys of its features (:func:`feature_names`).

Pure NumPy/SciPy, no ROS. Every function works in the unit of the signal it is given (``u``: m/s^2
for the simulator, g for the CWRU records); amplitudes are in ``u``, the squared envelope
spectrum in ``u^2``, frequencies in Hz, durations in s, and every ratio is dimensionless.

The pieces, in the order :func:`analyze` applies them, each in its own module:

1. **Spectrum** (:mod:`~bearing_ros.analysis.spectra`): the Welch amplitude spectrum, scaled so
   that a sinusoid of amplitude ``a`` reads ``a``.
2. **Band** (:mod:`~bearing_ros.analysis.kurtogram`): the band of largest spectral kurtosis in
   the fast kurtogram, guarded (:func:`candidate_bands`, :func:`band_quality`): the default
   resonance band is demodulated too and the band whose fault lines stand higher above their
   background is kept.
3. **Envelope** (:mod:`~bearing_ros.analysis.spectra`): the squared envelope spectrum of the
   band (or, when a speed channel varies, its order spectrum).
4. **Fault lines** (:mod:`~bearing_ros.analysis.lines`, :mod:`~bearing_ros.analysis.speed`): the
   kinematic lines, their harmonics and sidebands against their local background, searched
   again at the shaft speed they refine.
5. **Indicators** (:mod:`~bearing_ros.analysis.indicators`): RMS, kurtosis, crest factor, peak,
   spectral entropy and centroid.
6. **Decision** (:mod:`~bearing_ros.analysis.decision`): none / outer / inner / ball / unknown
   with a confidence, from each family's fundamental and its confirming lines.

The settings are :class:`~bearing_ros.analysis.diagnostics_config.DiagnosticsConfig`;
:class:`~bearing_ros.analysis.rolling.RollingAnalyzer` runs the same analysis on a stream.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import numpy as np
from scipy import fft as sfft

from ..physics.bearing import Bearing, FaultFrequencies, fault_frequencies
from . import order
from .decision import FAULT_FUNDAMENTALS, FaultDecision, decide_fault
from .diagnostics_config import DiagnosticsConfig
from .indicators import INDICATORS, Moments, indicators
from .kurtogram import default_resonance_band, kurtogram
from .lines import Line, first_pass, line_names
from .spectra import (Spectrum, amplitude_spectrum, check_signal, envelope_order_spectrum,
                      squared_envelope_spectrum)
from .speed import fault_lines

def feature_names() -> tuple[str, ...]:
    """Every key of :attr:`Analysis.features`, the single list the reports and JSON use."""
    lines = [f"{name}_{kind}" for name in line_names() for kind in ("amp", "ratio")]
    return INDICATORS + ("shaft_hz_measured", "band_low_hz", "band_high_hz") + tuple(lines)


@dataclass(frozen=True)
class Analysis:
    """Everything the monitor derives from one window of one channel.

    Attributes:
        features: the indicators, ``shaft_hz_measured``, the demodulation band and
            ``<line>_amp`` / ``<line>_ratio`` for every line (keys: :func:`feature_names`).
        lines: the envelope lines by name.
        decision: the fault call from the lines.
        band_hz: the demodulation band used, Hz.
        band_source: ``fixed``, ``kurtogram`` or ``resonance`` (the guard's default band).
        spectrum: Welch amplitude spectrum, signal units.
        envelope: squared envelope spectrum, signal units squared.
        fault_hz: the kinematic frequencies at the measured speed, Hz.
        end_sample: index one past the window's last sample (in the stream, or the record).
    """

    features: dict[str, float]
    lines: dict[str, Line]
    decision: FaultDecision
    band_hz: tuple[float, float]
    band_source: str
    spectrum: Spectrum
    envelope: Spectrum
    fault_hz: FaultFrequencies
    end_sample: int = 0
    order_tracked: bool = False
    """True when the envelope was resampled to shaft angle (:func:`envelope_order_spectrum`):
    the speed channel varied by more than the line search's ``tolerance`` in the window; the
    envelope's axis is then order times the mean shaft speed, Hz."""


def min_duration_s(freqs: FaultFrequencies, config: DiagnosticsConfig) -> float:
    """Shortest record :func:`analyze` accepts: two Welch segments and ten ball passes, s."""
    return max(2 * config.segment_s, 10.0 / max(freqs.bpfo_hz, 1e-9))


def band_quality(first: Iterable[Line]) -> float:
    """How far the best fault fundamental of a :func:`~bearing_ros.analysis.lines.first_pass`
    stands above its background (the guard's measure)."""
    fundamentals = {name for names in FAULT_FUNDAMENTALS.values() for name in names}
    return max(ln.ratio for ln in first if ln.name in fundamentals)


def candidate_bands(x: np.ndarray, fs_hz: float, freqs: FaultFrequencies,
                    config: DiagnosticsConfig, x_fft: np.ndarray) -> list[tuple[str, tuple]]:
    """The bands to demodulate: the fixed one, or the kurtogram's and the guard's default.

    A kurtogram band must be at least twice as wide as the highest envelope line searched (2
    BPFI), and start above it, so that the lines and their sidebands survive demodulation.
    """
    if config.band_hz is not None:
        return [("fixed", config.band_hz)]
    nyquist = fs_hz / 2
    highest = 2 * max(freqs.bpfi_hz, freqs.bpfo_hz, 2 * freqs.bsf_hz + freqs.ftf_hz)
    resonance = config.resonance_band_hz or default_resonance_band(fs_hz)
    resonance = (resonance[0], min(resonance[1], 0.98 * nyquist))
    out = []
    try:
        kg = kurtogram(x, fs_hz, config.kurtogram_level, x_fft, min_width_hz=2 * highest)
        out.append(("kurtogram", kg.best(min_width_hz=2 * highest, min_low_hz=highest)))
    except ValueError:  # record too short for a band that wide: the guard's band alone
        pass
    out.append(("resonance", resonance))
    return out


def analyze(x: np.ndarray, fs_hz: float, bearing: Bearing, rpm: float,
            config: DiagnosticsConfig = DiagnosticsConfig(), *,
            moments: Moments | None = None, spectrum: Spectrum | None = None,
            shaft_hz: np.ndarray | None = None) -> Analysis:
    """Analyse one window of one channel (units of ``x``) at nominal speed ``rpm``.

    ``moments`` and ``spectrum`` may be given when the caller keeps them incrementally
    (:class:`~bearing_ros.analysis.rolling.RollingAnalyzer`); they must be those of ``x``.

    ``shaft_hz``: the measured shaft speed of every sample, rev/s (a speed channel, or
    :func:`~bearing_ros.analysis.order.angle_from_tacho` / :func:`~bearing_ros.analysis.order.
    track_speed` made into one); it then replaces ``rpm`` as the speed (its mean; not refined
    from the lines, which a ball defect's cage sidebands would pull by 1 %). When
    it varies by more than ``config.tolerance`` (``max / min - 1``) the envelope is analysed over
    shaft angle (:func:`envelope_order_spectrum`: the order domain) and mains lines, which do not
    stay at one order, are not masked.

    Raises:
        ValueError: for a signal that is not 1-D, holds NaN, is too short or is constant, or a
            speed channel that is not one positive value per sample.
    """
    tracked = False
    x = np.asarray(x, dtype=float)
    if shaft_hz is not None and x.ndim == 1:  # (the signal's own checks follow)
        speed_ch = order.check_speed(shaft_hz, x.size)
        angle = order.angle_from_speed(speed_ch, fs_hz)
        rpm = 60.0 * float(angle[-1]) / max((speed_ch.size - 1) / fs_hz, 1e-300)
        tracked = order.speed_variation(speed_ch) > config.tolerance
    nominal = fault_frequencies(bearing, rpm)
    x = check_signal(x, fs_hz, min_duration_s(nominal, config))
    if moments is None:
        moments = Moments.of(x)
    if moments.m2 == 0.0:
        raise ValueError("signal is constant: nothing to analyse")
    if spectrum is None:
        spectrum = amplitude_spectrum(x, fs_hz, config.segment_s)
    x_fft = sfft.rfft(x - moments.mean)
    line_config = replace(config, mains_hz=()) if tracked else config
    # the kurtogram's band must hold the lines at the fastest speed of the window
    widest = fault_frequencies(bearing, 60.0 * float(speed_ch.max())) if tracked else nominal
    best = None
    for source, band in candidate_bands(x, fs_hz, widest, config, x_fft):
        if tracked:
            ses, mean_hz = envelope_order_spectrum(x, fs_hz, band, angle, x_fft)
            nominal = fault_frequencies(bearing, 60.0 * mean_hz)
        else:
            ses = squared_envelope_spectrum(x, fs_hz, band, x_fft)
        first = first_pass(ses, nominal, line_config)
        quality = band_quality(first)
        if best is None or quality > best[0]:
            best = (quality, source, band, ses, first)
    _, source, band, ses, first = best
    lines, speed = fault_lines(ses, nominal, line_config, refine=shaft_hz is None, first=first)
    features = indicators(moments, spectrum, config.centroid_band_hz)
    features["shaft_hz_measured"] = speed * nominal.fr_hz
    features["band_low_hz"], features["band_high_hz"] = float(band[0]), float(band[1])
    for name, line in lines.items():
        features[f"{name}_amp"] = line.amplitude
        features[f"{name}_ratio"] = line.ratio
    measured = fault_frequencies(bearing, speed * nominal.fr_hz * 60.0)
    return Analysis(features, lines, decide_fault(lines, config), (float(band[0]), float(band[1])),
                    source, spectrum, ses, measured, x.size, tracked)

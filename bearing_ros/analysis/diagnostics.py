"""The analysis of one window of one channel: :func:`analyze`, its result :class:`Analysis` and
the keys of its features (:func:`feature_names`).

Pure NumPy/SciPy, no ROS. Every function works in the unit of the signal it is given (``u``: m/s^2
for the simulator, g for the CWRU records); amplitudes are in ``u``, the squared envelope
spectrum in ``u^2``, frequencies in Hz, durations in s, and every ratio is dimensionless.

The pieces, in the order :func:`analyze` applies them, each in its own module:

1. **Spectrum** (:mod:`~bearing_ros.analysis.spectra`): the Welch amplitude spectrum, scaled so
   that a sinusoid of amplitude ``a`` reads ``a``; and the window's own FFT.
2. **Shaft** (:mod:`~bearing_ros.analysis.speed`): the shaft comb in the raw spectrum near the
   stated speed; where it is not, where the signal's shaft lines are (the input check).
3. **Bands** (:mod:`~bearing_ros.analysis.kurtogram`): the kurtogram cells of largest spectral
   kurtosis and the default resonance band (:func:`~bearing_ros.analysis.kurtogram.
   search_bands`).
4. **Envelopes** (:mod:`~bearing_ros.analysis.spectra`): the squared envelope spectrum of each
   band (or, when a speed channel varies, its order spectrum).
5. **Evidence** (:mod:`~bearing_ros.analysis.evidence`, :mod:`~bearing_ros.analysis.lines`):
   every fault family's best-aligned comb over the bands, against the alignment null.
6. **Decision** (:mod:`~bearing_ros.analysis.decision`): none / outer / inner / ball / unknown
   with a confidence, the speed used and the input check.
7. **Features** (:mod:`~bearing_ros.analysis.indicators`, :func:`~bearing_ros.analysis.lines.
   measure_lines`): RMS, kurtosis, crest factor, peak, spectral entropy and centroid, and the
   named envelope lines at the speed used in the band the call rests on.

The settings are :class:`~bearing_ros.analysis.diagnostics_config.DiagnosticsConfig`;
:class:`~bearing_ros.analysis.rolling.RollingAnalyzer` runs the same analysis on a stream.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import fft as sfft

from ..physics.bearing import Bearing, FaultFrequencies, fault_frequencies
from . import order
from .decision import FaultDecision, decide
from .diagnostics_config import DiagnosticsConfig
from .evidence import Evidence, envelope_evidence, evidence_from_spectra
from .indicators import INDICATORS, Moments, indicators
from .kurtogram import search_bands
from .lines import Line, line_names, measure_lines
from .spectra import (Spectrum, amplitude_spectrum, check_signal, envelope_order_spectrum,
                      squared_envelope_spectrum)
from .speed import KNOWN, Shaft, find_shaft

ENVELOPE_TOP_HZ = 1700.0
"""The envelope spectra searched reach this at 1800 rpm (more in proportion above), Hz."""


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
        lines: the named envelope lines (at the speed used, in the band the call rests on).
        decision: the fault call from the combs, the speed used and the input check.
        band_hz: the band of the call's comb (or of the most significant one), Hz.
        band_source: ``fixed``, ``kurtogram`` or ``resonance`` (the default resonance band).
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
    the speed channel varied by more than ``family_slip`` in the window; the envelope's axis is
    then order times the mean shaft speed, Hz."""
    shaft: Shaft = KNOWN
    """The shaft search of the window (:func:`~bearing_ros.analysis.speed.find_shaft`; known
    with a speed channel): a stream reuses its wide search (``analyze(..., wide=)``)."""
    evidence: Evidence | None = None
    """The families' evidence the decision was made on (:func:`~bearing_ros.analysis.decision.
    decide` of it with other decision settings gives their call)."""


def min_duration_s(freqs: FaultFrequencies, config: DiagnosticsConfig) -> float:
    """Shortest record :func:`analyze` accepts: two Welch segments and ten ball passes, s."""
    return max(2 * config.segment_s, 10.0 / max(freqs.bpfo_hz, 1e-9))


def _powers(spectra: list[Spectrum], top_hz: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The squared envelope spectra as one array of power rows up to ``top_hz`` (zero beyond a
    band's own reach), their means and the bin width of the first, Hz."""
    df = spectra[0].resolution_hz
    top = int(top_hz / df) + 2
    rows = np.zeros((len(spectra), top))
    for row, ses in zip(rows, spectra):
        a = ses.amplitude[:top]
        row[:a.size] = a * a
    return rows, np.array([ses.mean for ses in spectra]), df


def analyze(x: np.ndarray, fs_hz: float, bearing: Bearing, rpm: float,
            config: DiagnosticsConfig = DiagnosticsConfig(), *,
            moments: Moments | None = None, spectrum: Spectrum | None = None,
            shaft_hz: np.ndarray | None = None, wide: Shaft | None = None) -> Analysis:
    """Analyse one window of one channel (units of ``x``) at stated speed ``rpm``.

    ``moments`` and ``spectrum`` may be given when the caller keeps them incrementally
    (:class:`~bearing_ros.analysis.rolling.RollingAnalyzer`); they must be those of ``x``.
    ``wide``: the :attr:`Analysis.shaft` of an earlier window of the same stream whose wide
    search is to be reused (the input check's search over 0.25-4x is a check of the stream's
    facts, not of the bearing); None searches.

    ``shaft_hz``: the measured shaft speed of every sample, rev/s (a speed channel, or
    :func:`~bearing_ros.analysis.order.angle_from_tacho` / :func:`~bearing_ros.analysis.order.
    track_speed` made into one); it then replaces ``rpm`` as the speed (its mean; no shaft
    search, no input check). When it varies by more than ``config.family_slip`` (``max / min -
    1``) the envelopes are analysed over shaft angle (:func:`envelope_order_spectrum`: the order
    domain) and mains lines, which do not stay at one order, are not masked.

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
        tracked = order.speed_variation(speed_ch) > config.family_slip
    nominal = fault_frequencies(bearing, rpm)
    x = check_signal(x, fs_hz, min_duration_s(nominal, config))
    if moments is None:
        moments = Moments.of(x)
    if moments.m2 == 0.0:
        raise ValueError("signal is constant: nothing to analyse")
    if spectrum is None:
        spectrum = amplitude_spectrum(x, fs_hz, config.segment_s)
    x_fft = sfft.rfft(x - moments.mean)
    if shaft_hz is not None:
        shaft = KNOWN
    else:
        orders = (nominal.bpfo_hz / nominal.fr_hz, nominal.bpfi_hz / nominal.fr_hz)
        shaft = find_shaft(x_fft.real ** 2 + x_fft.imag ** 2, fs_hz / x.size, rpm, config,
                           orders, wide=wide is None)
        if wide is not None and not shaft.found:
            shaft = replace(shaft, wide_factor=wide.wide_factor, wide_log10_p=wide.wide_log10_p)
    if config.band_hz is not None:
        bands, source = [config.band_hz], ["fixed"]
    else:
        # with a speed channel every cell (the speed is known: no joint search to pay for; the
        # research's run-up ball windows were judged so)
        bands = search_bands(x, fs_hz, None if shaft_hz is not None else config.bands,
                             config.resonance_band_hz, x_fft)
        source = ["kurtogram"] * (len(bands) - 1) + ["resonance"]
    if tracked:
        spectra = []
        for band in bands:
            ses, mean_hz = envelope_order_spectrum(x, fs_hz, band, angle, x_fft)
            spectra.append(ses)
        nominal = fault_frequencies(bearing, 60.0 * mean_hz)
        config = replace(config, mains_hz=())
    else:
        spectra = [squared_envelope_spectrum(x, fs_hz, band, x_fft) for band in bands]
    powers, means, df = _powers(spectra, ENVELOPE_TOP_HZ * max(1.0, nominal.fr_hz * 60 / 1800))
    if shaft_hz is not None:
        ev = Evidence(shaft, envelope_evidence(powers, means, df, nominal, shaft, config),
                      nominal)
    else:
        ev = evidence_from_spectra(shaft, powers, means, df, nominal, config)
    decision = decide(ev, config)
    row = ev.families[decision.family].comb.band if decision.family else \
        min(ev.families.values(), key=lambda e: e.log10_p).comb.band
    ses, band = spectra[row], bands[row]
    speed = decision.speed_factor
    lines = measure_lines(ses, nominal, speed, config.mains_hz, config.mains_tolerance)
    features = indicators(moments, spectrum, config.centroid_band_hz)
    features["shaft_hz_measured"] = speed * nominal.fr_hz
    features["band_low_hz"], features["band_high_hz"] = float(band[0]), float(band[1])
    for name, line in lines.items():
        features[f"{name}_amp"] = line.amplitude
        features[f"{name}_ratio"] = line.ratio
    measured = fault_frequencies(bearing, speed * nominal.fr_hz * 60.0)
    return Analysis(features, lines, decision, (float(band[0]), float(band[1])), source[row],
                    spectrum, ses, measured, x.size, tracked, shaft, ev)

"""Vibration diagnostics: spectra, envelope analysis, fault lines, indicators, fault decision.

Pure NumPy/SciPy, no ROS. Every function works in the unit of the signal it is given (``u``: m/s^2
for the simulator, g for the CWRU records); amplitudes are in ``u``, the squared envelope
spectrum in ``u^2``, frequencies in Hz, and every ratio is dimensionless.

Pieces, in the order :func:`analyze` applies them:

1. **Spectrum.** :func:`amplitude_spectrum`: Welch average of Hann-windowed segments (50 %
   overlap), scaled so that a sinusoid of amplitude ``a`` reads ``a``.
2. **Band.** :func:`kurtogram`: spectral kurtosis of the complex envelope in the bands of the fast
   kurtogram (Antoni 2007; levels 0, 1, 1.6, 2, 2.6, ...: ``2^k`` and ``3 2^(k-1)`` equal bands
   over ``[0, fs/2]``). The filter bank is the ideal one, realised in the frequency domain (a
   band's bins of one FFT, inverse-transformed at the band's own rate) rather than Antoni's
   quasi-analytic FIR tree; the band partition and the statistic (``E|c|^4 / E^2|c|^2 - 2``) are
   his. The choice is known to pick poor bands on some real records, so :func:`analyze` guards it:
   it also demodulates a default resonance band (:func:`default_resonance_band`) and keeps the
   band whose fault lines stand higher above their background.
3. **Envelope.** :func:`squared_envelope_spectrum`: band-pass (the band's FFT bins), analytic
   signal (Hilbert, one-sided spectrum), squared magnitude, its amplitude spectrum.
4. **Fault lines.** :func:`fault_lines`: the amplitude of fr, FTF, BPFO, BPFI, BSF and their second
   harmonics, the inner-race sidebands BPFI -/+ fr and the cage sidebands 2 BSF -/+ FTF, each
   also as a ratio to the local background (median of the envelope spectrum around the line).
   Lines are first searched within +/- ``tolerance`` (1.5 %) of nominal, the shaft speed is
   refined from the lines that stand out (:func:`speed_candidates`; the candidate at which a
   fault family's evidence is strongest), and the lines are searched again within +/-
   ``fine_tolerance`` of the refined positions. Bins within ``mains_tolerance`` (0.2 %, at least
   the nearest bin) of a harmonic of the mains (50 and 60 Hz) are never taken as a
   bearing line, so a mains line 1 % from BPFI is not called a fault; a bearing line closer than
   that to a mains harmonic is lost with it (set ``mains_hz=()`` where there is no mains pick-up).
5. **Indicators.** :func:`indicators`: RMS, kurtosis, crest factor, peak, spectral entropy and the
   spectral centroid (eq. (13)) over a configurable band; see :func:`indicators` for definitions.
6. **Decision.** :func:`decide_fault`: none / outer / inner / ball / unknown with a confidence,
   from each family's fundamental (its ratio to the background and its depth, the share of the
   band's power it carries) and its confirming lines (a line on a harmonic or a sideband of a
   stronger family counts for that family only).

:class:`RollingAnalyzer` runs the same analysis on a stream with a window and a hop; the moments
and the Welch segments are kept per hop, so that part of the work per update is proportional to
the hop, and a gap or a change of sample rate restarts the window.
"""

from __future__ import annotations

import functools
import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Iterable, Mapping, Sequence

import numpy as np
from scipy import fft as sfft

from ..physics.bearing import Bearing, FaultFrequencies, fault_frequencies
from . import order

FAULTS: tuple[str, ...] = ("none", "outer", "inner", "ball", "unknown")
"""Values of the fault decision."""

LINE_FAMILIES: tuple[str, ...] = ("fr", "ftf", "bpfo", "bpfi", "bsf")
"""Kinematic frequencies whose envelope lines are measured (harmonics 1 and 2 of each)."""

SIDEBANDS: tuple[tuple[str, str, str, int], ...] = (
    ("bpfi_sbl", "bpfi", "fr", -1), ("bpfi_sbu", "bpfi", "fr", +1),
    ("bsf2_sbl", "bsf2", "ftf", -1), ("bsf2_sbu", "bsf2", "ftf", +1),
)
"""Sidebands as (name, carrier line, modulating family, sign): BPFI -/+ fr, 2 BSF -/+ FTF."""

INDICATORS: tuple[str, ...] = ("rms", "kurtosis", "crest_factor", "peak", "entropy", "centroid_hz")
"""Names of the scalar indicators of :func:`indicators`, in this order."""

FAULT_FAMILY = {"outer": "bpfo", "inner": "bpfi", "ball": "bsf2"}
"""The envelope line whose family identifies each fault (a ball defect strikes both races:
2 BSF)."""

FAULT_FUNDAMENTALS = {"outer": ("bpfo",), "inner": ("bpfi",), "ball": ("bsf2", "bsf", "ftf")}
"""The lines that can carry each fault's evidence; the strongest counts (:func:`fundamental`).
A ball defect strikes the outer and the inner race once each per ball revolution: 2 BSF when the
two strikes reach the sensor alike, 1x BSF (with 2 BSF its harmonic) when one path dominates;
and the cage carries the defective ball through the load zone once per revolution of the cage,
so its strikes come in bursts at FTF, whose line can be the strongest of all (the model's ball
records: FTF at depth 1.8, against at most 0.24 in its race and healthy records and in CWRU's)."""

FAULT_SUPPORT = {"outer": ("bpfo2",), "inner": ("bpfi2", "bpfi_sbl", "bpfi_sbu"),
                 "ball": ("bsf", "bsf2", "bsf2_sbl", "bsf2_sbu", "ftf2")}
"""Lines that confirm each fault (other than its :func:`fundamental`): second harmonic, inner-race
fr sidebands, ball 1x / 2x BSF, the cage (FTF) sidebands of 2 BSF and the cage's 2nd harmonic."""


def line_names() -> tuple[str, ...]:
    """Names of every measured envelope line: ``fr, fr2, ftf, ftf2, ..., bpfi_sbl, ...``."""
    names = [f"{fam}{h if h > 1 else ''}" for fam in LINE_FAMILIES for h in (1, 2)]
    return tuple(names) + tuple(s[0] for s in SIDEBANDS)


def feature_names() -> tuple[str, ...]:
    """Every key of :attr:`Analysis.features`, the single list the reports and JSON use."""
    lines = [f"{name}_{kind}" for name in line_names() for kind in ("amp", "ratio")]
    return INDICATORS + ("shaft_hz_measured", "band_low_hz", "band_high_hz") + tuple(lines)


@dataclass(frozen=True)
class DiagnosticsConfig:
    """Settings of the analysis (defaults are the ones the tests and the benchmark use).

    Attributes:
        segment_s: Welch segment length, s (resolution 1/segment_s Hz).
        centroid_band_hz: band of the spectral centroid and the spectral entropy, Hz; ``None``
            for 0 .. fs/2. The low band tracks clearance best (prior work).
        band_hz: fixed demodulation band, Hz; ``None`` chooses it with the kurtogram (guarded).
        resonance_band_hz: the guard's default band, Hz; ``None`` for
            :func:`default_resonance_band`.
        kurtogram_level: deepest kurtogram level.
        tolerance: half-width of the first line search, relative to the nominal frequency.
        fine_tolerance: half-width of the second search around the speed-refined position.
        mains_hz: mains fundamentals whose harmonics are never bearing lines; ``()`` to disable.
        mains_tolerance: relative half-width of a masked mains harmonic.
        background_width: half-width of the background window around a line, relative.
        detect_ratio: ratio of a family's fundamental to background that counts as a line.
        detect_depth: least depth (:attr:`Line.depth`: amplitude over the envelope's mean) of a
            family's fundamental that counts as a fault: the impacts of a spall carry a good
            share of the demodulated band's power (depth 1-2), the ball-pass modulation every
            loaded bearing shows only a little of it (see :func:`decide_fault`).
        confirm_ratio: ratio a second harmonic or a sideband needs to confirm a fault.
        dominance: how many times the best family's evidence must exceed the next one's.
    """

    segment_s: float = 0.125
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


# --- input checks -------------------------------------------------------------------------------

def check_signal(x: np.ndarray, fs_hz: float, min_duration_s: float = 0.0) -> np.ndarray:
    """A 1-D finite float64 copy-free view of ``x``, or a one-line :class:`ValueError`."""
    if not (isinstance(fs_hz, (int, float)) and math.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"sample rate must be a positive number of Hz, got {fs_hz!r}")
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"expected a 1-D signal, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"signal holds {int(np.count_nonzero(~np.isfinite(x)))} NaN/inf samples")
    need = max(16, int(math.ceil(min_duration_s * fs_hz)))
    if x.size < need:
        raise ValueError(f"signal too short: {x.size} samples ({x.size / fs_hz:.3g} s), "
                         f"need at least {need} ({need / fs_hz:.3g} s)")
    return x


# --- spectra ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Spectrum:
    """A one-sided spectrum: ``amplitude[k]`` at ``freqs_hz[k]`` (units: see the producer).

    ``mean`` is the mean of the transformed signal where it was removed before the transform
    (the squared envelope's: the demodulated band's mean power); 0 where not known.
    """

    freqs_hz: np.ndarray
    amplitude: np.ndarray
    mean: float = 0.0

    @property
    def resolution_hz(self) -> float:
        return float(self.freqs_hz[1] - self.freqs_hz[0])


def segment_length(fs_hz: float, segment_s: float, n: int) -> int:
    """Welch segment length in samples: ``segment_s`` worth, even, at most ``n``, at least 16."""
    m = int(round(fs_hz * segment_s))
    m = min(m, n)
    return max(16, m - (m % 2))


def welch_power_sum(x: np.ndarray, nperseg: int) -> tuple[np.ndarray, int]:
    """Sum over segments of ``|rfft(w * (seg - mean(seg)))|^2`` and their count.

    Segments of ``nperseg`` samples (Hann window ``w``) start at 0, ``nperseg/2``, ... and end
    inside ``x``. A sum (not a mean) so that a stream can add the segments of several hops.
    """
    step = nperseg // 2
    count = 0 if x.size < nperseg else (x.size - nperseg) // step + 1
    if count == 0:
        return np.zeros(nperseg // 2 + 1), 0
    idx = np.arange(count)[:, None] * step + np.arange(nperseg)[None, :]
    seg = x[idx]
    seg = (seg - seg.mean(axis=1, keepdims=True)) * _hann(nperseg)
    return (np.abs(sfft.rfft(seg, axis=1)) ** 2).sum(axis=0), count


@functools.lru_cache(maxsize=16)
def _hann(n: int) -> np.ndarray:
    """The periodic Hann window of ``n`` samples (exact 50 % overlap-add), read-only: every
    window of a stream asks for the same one."""
    w = np.hanning(n + 1)[:-1]
    w.flags.writeable = False
    return w


def spectrum_from_power(power_sum: np.ndarray, count: int, nperseg: int,
                        fs_hz: float) -> Spectrum:
    """Amplitude spectrum from :func:`welch_power_sum`: ``2 sqrt(mean power) / sum(w)``."""
    amp = 2.0 * np.sqrt(power_sum / max(count, 1)) / _hann(nperseg).sum()
    amp[0] /= 2.0   # DC and (even length) Nyquist have no negative-frequency twin
    amp[-1] /= 2.0
    return Spectrum(np.fft.rfftfreq(nperseg, 1.0 / fs_hz), amp)


def amplitude_spectrum(x: np.ndarray, fs_hz: float, segment_s: float = 0.125) -> Spectrum:
    """Welch-averaged amplitude spectrum, signal units (a sinusoid of amplitude a reads a)."""
    x = check_signal(x, fs_hz)
    nperseg = segment_length(fs_hz, segment_s, x.size)
    power, count = welch_power_sum(x, nperseg)
    return spectrum_from_power(power, count, nperseg, fs_hz)


def _band_bins(n: int, fs_hz: float, band_hz: tuple[float, float]) -> tuple[int, int]:
    """First and one-past-last rfft bin of ``band_hz`` for an ``n``-point transform."""
    df = fs_hz / n
    lo = max(1, int(math.ceil(band_hz[0] / df)))
    hi = min(n // 2, int(math.floor(band_hz[1] / df))) + 1
    if hi - lo < 4:
        raise ValueError(f"band {band_hz[0]:g}-{band_hz[1]:g} Hz holds fewer than 4 frequency "
                         f"bins at {fs_hz:g} Hz and {n} samples")
    return lo, hi


def band_envelope(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                  x_fft: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Squared envelope ``|z|^2`` of ``x`` band-passed to ``band_hz`` (signal units squared) and
    its sample rate, Hz.

    The band's rfft bins, doubled (one-sided: the analytic signal), are inverse-transformed at
    at least twice the band's width (so the squared magnitude does not alias), giving the complex
    envelope ``z`` over the record's duration. ``x_fft`` may pass ``rfft(x - mean(x))`` already
    computed.
    """
    n = x.size
    spec = sfft.rfft(x - x.mean()) if x_fft is None else x_fft
    lo, hi = _band_bins(n, fs_hz, band_hz)
    m = sfft.next_fast_len(2 * (hi - lo))
    padded = np.zeros(m, dtype=complex)
    padded[: hi - lo] = 2.0 * spec[lo:hi]
    z = sfft.ifft(padded) * (m / n)
    return z.real ** 2 + z.imag ** 2, fs_hz * m / n


def _line_spectrum(y: np.ndarray, fs_hz: float) -> Spectrum:
    """One-sided amplitude spectrum of ``y`` with its mean removed (and kept as ``mean``)."""
    mean = float(y.mean())
    amp = 2.0 * np.abs(sfft.rfft(y - mean)) / y.size
    return Spectrum(np.arange(amp.size) * (fs_hz / y.size), amp, mean)


def squared_envelope_spectrum(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                              x_fft: np.ndarray | None = None) -> Spectrum:
    """Squared envelope spectrum of ``x`` band-passed to ``band_hz``, in signal units squared:
    the one-sided amplitude spectrum of :func:`band_envelope` with its mean removed, and its
    ``mean`` that mean. Its resolution is ``fs / len(x)``."""
    env, fs_env = band_envelope(x, fs_hz, band_hz, x_fft)
    return _line_spectrum(env, fs_env)


def plain_envelope_spectrum(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float]
                            ) -> Spectrum:
    """Envelope spectrum of ``x`` band-passed to ``band_hz``, in signal units: the amplitude
    spectrum of the envelope ``|z|`` (the square root of :func:`band_envelope`), the form of the
    older literature; the monitor uses :func:`squared_envelope_spectrum`."""
    env, fs_env = band_envelope(x, fs_hz, band_hz)
    return _line_spectrum(np.sqrt(env), fs_env)


def envelope_order_spectrum(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                            angle_rev: np.ndarray, x_fft: np.ndarray | None = None
                            ) -> tuple[Spectrum, float]:
    """The squared envelope resampled to uniform shaft angle (:mod:`~bearing_ros.analysis.order`),
    its spectrum, and the mean shaft speed, rev/s.

    ``angle_rev`` is the shaft angle of every sample of ``x``, revolutions. The envelope is
    resampled with at least its own rate at the slowest speed; the spectrum's axis is the order
    times the mean speed (Hz at the mean speed), so a fault line of order ``q`` sits at ``q``
    times the mean shaft frequency whatever the speed did, and the line search at the mean speed
    applies unchanged. Resolution: one over the revolutions covered, in orders.
    """
    env, fs_env = band_envelope(x, fs_hz, band_hz, x_fft)
    t = np.arange(x.size) / fs_hz
    angle_env = np.interp(np.arange(env.size) / fs_env, t, angle_rev)
    slowest = float(np.min(np.diff(angle_rev))) * fs_hz
    per_rev = math.ceil(fs_env / slowest)
    resampled, revs = order.resample_to_angle(env, angle_env, per_rev)
    mean_hz = (angle_rev[-1] - angle_rev[0]) / t[-1]
    return _line_spectrum(resampled, per_rev * mean_hz), float(mean_hz)


# --- kurtogram ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Kurtogram:
    """Spectral kurtosis per level and band.

    Attributes:
        levels: level of each row (0, 1, 1.585, 2, 2.585, ...).
        kurtosis: one array per level, one value per band (equal bands over 0 .. fs/2).
        fs_hz: sample rate of the signal.
    """

    levels: tuple[float, ...]
    kurtosis: tuple[np.ndarray, ...]
    fs_hz: float

    def band(self, level_index: int, band_index: int) -> tuple[float, float]:
        """Band edges, Hz, of one cell."""
        width = self.fs_hz / 2 / self.kurtosis[level_index].size
        return band_index * width, (band_index + 1) * width

    def best(self, min_width_hz: float = 0.0, min_low_hz: float = 0.0) -> tuple[float, float]:
        """The band of largest kurtosis among bands at least ``min_width_hz`` wide starting at or
        above ``min_low_hz``.

        Raises:
            ValueError: when no band satisfies the constraints.
        """
        best, where = -np.inf, None
        for li, row in enumerate(self.kurtosis):
            width = self.fs_hz / 2 / row.size
            if width < min_width_hz:
                continue
            first = int(math.ceil(min_low_hz / width - 1e-9))
            if first < row.size and row[first:].max() > best:
                best, where = float(row[first:].max()), (li, first + int(np.argmax(row[first:])))
        if where is None:
            raise ValueError("no kurtogram band is wide enough for the fault lines")
        return self.band(*where)


def kurtogram_bands(level: int) -> list[tuple[float, int]]:
    """(level, number of bands) of the fast kurtogram down to ``level``: 1, 2, 3, 4, 6, 8, 12..."""
    out = [(0.0, 1)]
    for k in range(1, level + 1):
        out.append((float(k), 2 ** k))
        if k < level:
            out.append((k + math.log2(3) - 1, 3 * 2 ** (k - 1)))
    return out


def kurtogram(x: np.ndarray, fs_hz: float, level: int = 6,
              x_fft: np.ndarray | None = None, min_width_hz: float = 0.0) -> Kurtogram:
    """Spectral kurtosis of ``x`` in the fast kurtogram's bands (see the module docstring).

    In each band the complex envelope ``c`` (the band's bins, inverse-transformed at the band's
    rate) gives ``K = mean|c|^4 / mean(|c|^2)^2 - 2`` (0 for Gaussian noise). Levels whose bands
    are narrower than ``min_width_hz`` (or than 8 bins) are not computed.
    """
    spec = sfft.rfft(x - x.mean()) if x_fft is None else x_fft
    positive = spec[: x.size // 2]
    levels, rows = [], []
    for lev, n_bands in kurtogram_bands(level):
        width = positive.size // n_bands
        if width < 8 or fs_hz / 2 / n_bands < min_width_hz:
            break
        cells = positive[: n_bands * width].reshape(n_bands, width)
        c = sfft.ifft(cells, n=sfft.next_fast_len(width), axis=1)
        p = c.real ** 2 + c.imag ** 2
        m2 = p.mean(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(m2 > 0, (p * p).mean(axis=1) / np.where(m2 > 0, m2, 1.0) ** 2 - 2, 0.0)
        levels.append(lev)
        rows.append(k)
    return Kurtogram(tuple(levels), tuple(rows), fs_hz)


def default_resonance_band(fs_hz: float) -> tuple[float, float]:
    """The guard's band when none is given: fs/6 .. 0.4 fs, Hz.

    Wide, above the fault lines' harmonics and below the anti-alias roll-off; it holds the
    6205's structural resonances at the CWRU rate (2-4.8 kHz at 12 kHz) and the model's 6.8-8.9
    kHz modes at 25.6 kHz.
    """
    return fs_hz / 6.0, 0.4 * fs_hz


# --- fault lines --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Line:
    """One envelope-spectrum line.

    Attributes:
        name: e.g. ``bpfo``, ``bpfo2`` (second harmonic), ``bpfi_sbl`` (BPFI - fr).
        expected_hz: where it was searched (after speed refinement), Hz.
        freq_hz: where its peak was found, Hz.
        amplitude: peak amplitude, units of the spectrum.
        ratio: amplitude over the local background (median around the line).
        depth: amplitude over the spectrum's mean (:attr:`Spectrum.mean`; for the squared
            envelope: twice the modulation index of the band's power at this line); ``inf``
            where the spectrum does not know its mean.
        bin_hz: the spectrum's resolution, Hz (0: not known).
    """

    name: str
    expected_hz: float
    freq_hz: float
    amplitude: float
    ratio: float
    depth: float = math.inf
    bin_hz: float = 0.0


def mains_mask(freqs_hz: np.ndarray, mains_hz: Sequence[float], tolerance: float,
               resolution_hz: float) -> np.ndarray:
    """True where a bin lies within ``tolerance`` (relative, at least half a bin: the nearest
    bin) of a mains harmonic k * f_mains.

    Narrow on purpose: a bearing line 1 % from a mains harmonic must survive. A bearing line
    closer than that to a mains harmonic cannot be told from it and is not used.
    """
    mask = np.zeros(freqs_hz.size, dtype=bool)
    for base in mains_hz:
        k = np.maximum(np.round(freqs_hz / base), 1.0)
        harmonic = k * base
        mask |= np.abs(freqs_hz - harmonic) <= np.maximum(tolerance * harmonic,
                                                          0.5 * resolution_hz)
    return mask


class _LineSearch:
    """Peak search in one spectrum, up to ``f_max_hz``, with masked mains bins and a median
    background."""

    def __init__(self, spectrum: Spectrum, config: DiagnosticsConfig, f_max_hz: float) -> None:
        self.df = spectrum.resolution_hz
        top = min(spectrum.freqs_hz.size, int(f_max_hz / self.df) + 2)
        self.f = spectrum.freqs_hz[:top]
        self.a = spectrum.amplitude[:top]
        self.config = config
        self.mean = spectrum.mean
        self.masked = mains_mask(self.f, config.mains_hz, config.mains_tolerance, self.df)
        self.floor = max(float(spectrum.amplitude.max()) * 1e-12, np.finfo(float).tiny)

    def peak(self, name: str, f0: float, tolerance: float) -> Line:
        half = max(tolerance * f0, 1.5 * self.df)
        lo = max(1, int(math.ceil((f0 - half) / self.df)))
        hi = min(self.f.size, int(math.floor((f0 + half) / self.df)) + 1)
        if hi <= lo:  # beyond the spectrum's range
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        cand = np.where(self.masked[lo:hi], -np.inf, self.a[lo:hi])
        i = lo + int(np.argmax(cand))
        if not np.isfinite(cand[i - lo]):  # the whole window sits on a mains harmonic
            return Line(name, f0, f0, 0.0, 0.0, 0.0, self.df)
        bw = max(self.config.background_width * f0, 15 * self.df)
        b_lo = max(1, int(math.ceil((f0 - bw) / self.df)))
        b_hi = min(self.f.size, int(math.floor((f0 + bw) / self.df)) + 1)
        around = self.a[b_lo:b_hi]
        background = max(float(np.partition(around, around.size // 2)[around.size // 2]),
                         self.floor)  # the (upper) median
        amp = float(self.a[i])
        depth = amp / self.mean if self.mean > 0 else math.inf
        return Line(name, f0, float(self.f[i]), amp, amp / background, depth, self.df)


def nominal_lines(freqs: FaultFrequencies) -> dict[str, float]:
    """Nominal frequency of every harmonic line of :data:`LINE_FAMILIES`, Hz."""
    base = freqs.as_dict()
    return {f"{fam}{h if h > 1 else ''}": h * base[f"{fam}_hz"]
            for fam in LINE_FAMILIES for h in (1, 2)}


SPEED_AGREEMENT = 0.003
"""Relative difference below which two speed factors are the same speed."""


def speed_candidates(lines: Iterable[Line], nominal: Mapping[str, float], min_ratio: float,
                     agreement: float = SPEED_AGREEMENT, most: int = 3) -> list[float]:
    """Speed factors (measured / nominal shaft speed) the lines that stand out propose, the
    best supported first (at most ``most``; ``[1.0]`` when no line stands out).

    Each line with ``ratio >= min_ratio`` proposes ``freq / nominal``, weighted by
    ``log(ratio)``; each proposal's cluster (the proposals within ``agreement``, relative) gives
    its weighted mean, ranked by the cluster's total weight.
    """
    props = [(ln.freq_hz / nominal[ln.name], math.log(ln.ratio)) for ln in lines
             if ln.ratio >= min_ratio and nominal.get(ln.name, 0) > 0]
    if not props:
        return [1.0]
    s = np.array([p[0] for p in props])
    w = np.array([p[1] for p in props])
    near = np.abs(s[:, None] - s[None, :]) <= agreement * s[:, None]
    support = (near * w[None, :]).sum(axis=1)
    out: list[float] = []
    for i in np.argsort(-support, kind="stable"):
        members = near[i]
        centre = float((s[members] * w[members]).sum() / w[members].sum())
        if all(abs(centre - c) > agreement * c for c in out):
            out.append(centre)
    return out[:most]


def _search(ses: Spectrum, freqs: FaultFrequencies, config: DiagnosticsConfig) -> _LineSearch:
    nominal = nominal_lines(freqs)
    reach = (1 + config.tolerance + config.background_width) * max(nominal.values()) \
        + freqs.fr_hz
    return _LineSearch(ses, config, reach + 20 * ses.resolution_hz)


def first_pass(ses: Spectrum, freqs: FaultFrequencies, config: DiagnosticsConfig,
               search: _LineSearch | None = None) -> list[Line]:
    """The wide (``tolerance``) search of the fault families' harmonics, at nominal speed."""
    search = search or _search(ses, freqs, config)
    return [search.peak(name, f0, config.tolerance) for name, f0 in nominal_lines(freqs).items()
            if not name.startswith(("fr", "ftf"))]


def band_quality(first: Iterable[Line]) -> float:
    """How far the best fault fundamental of a :func:`first_pass` stands above its background
    (the guard's measure)."""
    fundamentals = {name for names in FAULT_FUNDAMENTALS.values() for name in names}
    return max(ln.ratio for ln in first if ln.name in fundamentals)


PROPOSING = ("bpfo", "bpfo2", "bpfi", "bpfi2", "bsf2")
"""The lines whose positions propose the speed: each fault family's identifying line and its
second harmonic. Not 1x BSF: on the 6206 it lies 1.2 % from BPFI - 3 fr, a strong inner-race
sideband that pulled the speed 1 % off in 1 s windows of inner-race records."""


SPEED_TIE = 0.05
"""How much more evidence (log units) a later speed candidate needs to replace an earlier one:
a near tie (the same peaks found) goes to the better supported proposal, the nominal speed
(last) wins only when it is clearly better."""


def fault_lines(ses: Spectrum, freqs: FaultFrequencies,
                config: DiagnosticsConfig = DiagnosticsConfig(), *,
                refine: bool = True, first: Sequence[Line] | None = None
                ) -> tuple[dict[str, Line], float]:
    """Every line of :func:`line_names` in an envelope spectrum, and the refined speed factor.

    The speed factor multiplies the nominal shaft frequency to give the measured one: of the
    :func:`speed_candidates` the first pass proposes and the nominal speed, the one at which a
    fault family's evidence (:meth:`_Evidence.line_score`: its fundamental and its best
    confirming line) is strongest. One line can propose a wrong speed where it sits on another
    family's harmonic or sideband (on the 6206 at 900 rpm BPFI - 3 fr lies 1.2 % from BSF, on
    the 6205 2 BPFI 0.4 % from 3 BPFO); a family's fundamental with its confirming lines rarely
    can. With ``refine`` False (the speed was measured: a speed channel) it is 1 and the lines
    are searched within ``fine_tolerance`` of the nominal positions. ``first``: the
    :func:`first_pass` of ``ses``, when the caller made it already.
    """
    search = _search(ses, freqs, config)
    nominal = nominal_lines(freqs)
    candidates = [1.0]
    if refine:  # the first pass only proposes speeds
        if first is None:
            first = first_pass(ses, freqs, config, search)
        proposing = [ln for ln in first if ln.name in PROPOSING]
        candidates = speed_candidates(proposing, nominal, config.detect_ratio)
    if all(abs(c - 1.0) > SPEED_AGREEMENT for c in candidates):  # the nominal speed too
        candidates.append(1.0)
    best = None
    for speed in candidates:
        lines = _lines_at(search, freqs, nominal, speed, config)
        if len(candidates) == 1:
            return lines, speed
        tests = _Evidence(lines, config, skip=("ftf",))
        evidence = max(tests.line_score(fault) for fault in FAULT_FUNDAMENTALS)
        if best is None or evidence > best[0] + SPEED_TIE:
            best = (evidence, lines, speed)
    return best[1], best[2]


def _lines_at(search: _LineSearch, freqs: FaultFrequencies, nominal: Mapping[str, float],
              speed: float, config: DiagnosticsConfig) -> dict[str, Line]:
    """Every line searched within ``fine_tolerance`` of its position at speed factor ``speed``."""
    lines = {name: search.peak(name, speed * f0, config.fine_tolerance)
             for name, f0 in nominal.items()}
    fr = speed * freqs.fr_hz
    for name, carrier, family, sign in SIDEBANDS:
        offset = fr if family == "fr" else speed * freqs.ftf_hz
        centre = lines[carrier]
        f0 = (centre.freq_hz if centre.ratio >= config.confirm_ratio else centre.expected_hz)
        lines[name] = search.peak(name, f0 + sign * offset, config.fine_tolerance)
    return lines


HARMONICS_EXPLAINED = 4
"""A confirming line on one of the first this-many harmonics of a stronger family's fundamental
belongs to that family (e.g. 3 BPFO and 2 BPFI lie 0.4-0.7 % apart on the 6205 and 6206)."""

SIDEBANDS_EXPLAINED = {"outer": ("fr", 0), "inner": ("fr", 3), "ball": ("ftf", 2)}
"""Each family's modulation and how many of its sideband orders, on each side of every harmonic,
belong to that family: an inner-race spall turns with the shaft (BPFI -/+ k fr; on the 6206 at
900 rpm BPFI - 3 fr lies 1.2 % from BSF), a ball defect is carried by the cage (2 BSF -/+ k FTF)."""


def detection(line: Line, config: DiagnosticsConfig, depth: float | None = None) -> float:
    """How far a line clears detection, log units: the smaller of ``log(ratio / R_d)`` and
    ``log(depth / detect_depth)`` (positive: seen; ``depth``: instead of the line's own, e.g.
    :func:`family_depth`). Which of two lines *stands higher* is told by this margin."""
    depth = line.depth if depth is None else depth
    margin = math.log(max(line.ratio, 1e-300) / config.detect_ratio)
    if config.detect_depth > 0 and math.isfinite(depth):
        margin = min(margin, math.log(max(depth, 1e-300) / config.detect_depth))
    return margin


def family_depth(lines: Mapping[str, Line], name: str) -> float:
    """The depth of a line with its modulation sidebands (:data:`SIDEBANDS`: BPFI -/+ fr around
    BPFI, 2 BSF -/+ FTF around 2 BSF): the root sum square of their depths, the share of the
    band's power the modulated impacts carry (the modulation moves power from the line into its
    sidebands). Other lines: their own depth."""
    depths = [lines[name].depth] + [lines[sb].depth for sb, carrier, _, _ in SIDEBANDS
                                     if carrier == name and sb in lines]
    return math.sqrt(sum(d * d for d in depths)) if all(map(math.isfinite, depths)) \
        else lines[name].depth


class _Evidence:
    """The family tests of one set of lines, each line's :func:`detection` computed once (the
    decision asks for them many times), a carrier's with its sidebands (:func:`family_depth`).
    ``skip``: fundamentals not to use (the speed search leaves out the cage line: at its low
    frequency the search finds it over a wide range of speeds, so it cannot tell them apart)."""

    def __init__(self, lines: Mapping[str, Line], config: DiagnosticsConfig,
                 skip: tuple[str, ...] = ()) -> None:
        self.lines, self.config = lines, config
        self.fundamentals = {f: tuple(n for n in names if n not in skip)
                             for f, names in FAULT_FUNDAMENTALS.items()}
        self.margin = {name: detection(line, config, family_depth(lines, name))
                       for name, line in lines.items()}
        self.strength = {f: max(self.margin[n] for n in names)
                         for f, names in self.fundamentals.items()}
        self._fundamental: dict[str, Line | None] = {}

    def explained(self, line: Line, fault: str, above: float) -> bool:
        """Whether ``line`` belongs to another family than ``fault`` whose strongest
        fundamental is seen and stands higher than ``above`` (a :func:`detection` margin): it
        sits (within ``fine_tolerance``, at least the line's bin) on a harmonic ``k f1`` or a
        sideband ``k f1 -/+ j f_m`` of it (:data:`HARMONICS_EXPLAINED`,
        :data:`SIDEBANDS_EXPLAINED`), or, for the ball family, where it was searched
        (``expected_hz``) is a harmonic of the cage frequency (the comb of the cage's bursts;
        BPFO is its N_b-th)."""
        lines, config = self.lines, self.config
        cage = lines["ftf"].expected_hz
        tolerance = max(config.fine_tolerance * line.freq_hz, line.bin_hz)
        for other in self.fundamentals:
            if other == fault or self.strength[other] <= max(above, 0):
                continue
            if other == "ball" and cage > 0 and line.expected_hz > 0.5 * cage and \
                    abs(line.expected_hz - cage * round(line.expected_hz / cage)) <= tolerance:
                return True  # (kinematically: BPFO = N_b FTF whatever the resolution)
            carrier = lines[FAULT_FAMILY[other]]  # where found if it stands out, else where due
            f1 = carrier.freq_hz if carrier.ratio >= config.confirm_ratio else carrier.expected_hz
            modulation, orders = SIDEBANDS_EXPLAINED[other]
            fm = lines[modulation].expected_hz
            for k in range(1, HARMONICS_EXPLAINED + 1):
                rest = line.freq_hz - k * f1  # the nearest sideband order j of harmonic k
                j = max(-orders, min(orders, round(rest / fm))) if fm > 0 else 0
                if abs(rest - j * fm) <= tolerance:
                    return True
        return False

    def fundamental(self, fault: str) -> Line | None:
        if fault not in self._fundamental:
            own = [self.lines[n] for n in self.fundamentals[fault]
                   if not self.explained(self.lines[n], fault, self.margin[n])]
            self._fundamental[fault] = max(own, key=lambda ln: self.margin[ln.name]) \
                if own else None
        return self._fundamental[fault]

    def confirming_ratio(self, fault: str) -> float:
        """The best ratio among a fault's confirming lines, leaving out its fundamental and any
        line that another family whose fundamental stands higher explains
        (:meth:`explained`)."""
        own = self.fundamental(fault)
        if own is None:
            return 0.0
        above = self.margin[own.name]
        best = 0.0
        for name in FAULT_SUPPORT[fault]:
            line = self.lines[name]
            if name != own.name and not self.explained(line, fault, above):
                best = max(best, line.ratio)
        return best

    def line_score(self, fault: str) -> float:
        """Evidence for one fault: log of its fundamental's ratio (:func:`fundamental`), plus
        half the log of its best confirming line (:meth:`confirming_ratio`) when that passes
        ``confirm_ratio``."""
        own = self.fundamental(fault)
        if own is None:
            return 0.0
        r2 = self.confirming_ratio(fault)
        return math.log(max(own.ratio, 1.0)) + \
            (0.5 * math.log(r2) if r2 >= self.config.confirm_ratio else 0.0)


def fundamental(lines: Mapping[str, Line], fault: str,
                config: DiagnosticsConfig = DiagnosticsConfig()) -> Line | None:
    """The line of :data:`FAULT_FUNDAMENTALS` that stands highest (:func:`detection`) among
    those no other family explains (:meth:`_Evidence.explained`); None when another family
    explains them all (the fault then has no evidence of its own)."""
    return _Evidence(lines, config).fundamental(fault)


def _logistic(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-max(min(z, 50.0), -50.0)))


@dataclass(frozen=True)
class FaultDecision:
    """The fault call.

    Attributes:
        fault: one of :data:`FAULTS`.
        confidence: 0-1, how clearly the lines support the call (for ``none``: how clearly no
            family stands out).
        scores: :meth:`_Evidence.line_score` per fault.
    """

    fault: str
    confidence: float
    scores: dict[str, float]
    family: str = ""
    """The best-scoring fault whose fundamental is seen ("" when none is): for ``unknown`` the
    fault the lines lean to."""


def decide_fault(lines: Mapping[str, Line],
                 config: DiagnosticsConfig = DiagnosticsConfig()) -> FaultDecision:
    """The fault from the envelope lines against their background.

    Rules (``R_d`` = ``detect_ratio``, ``R_c`` = ``confirm_ratio``, ``D`` = ``dominance``):

    - A fault is *seen* when its fundamental (:func:`fundamental`: BPFO outer, BPFI inner, 2 BSF,
      1x BSF or FTF ball) reaches ``R_d`` times its background and, with its modulation
      sidebands (:func:`family_depth`), ``detect_depth`` times the envelope's mean
      (:func:`detection`). The depth is what tells impacts from modulation: a
      spall's impacts carry much of the demodulated band's power (measured depth 1.1-1.9: CWRU
      130 and 105, the model's spalls), while the ball-pass modulation that every loaded bearing
      shows, and that a long record lifts far above its background, carries little of it (CWRU
      118, a ball defect: a BPFO line 17 times its background at depth 0.22).
    - No family seen: ``none``.
    - The best-scoring seen family wins when its score beats every other family's by ``log D``
      and a confirming line (second harmonic, or a sideband: BPFI -/+ fr, 2 BSF -/+ FTF, or the
      other of 1x / 2x BSF; not one a stronger family explains) reaches ``R_c``; otherwise
      ``unknown`` (lines stand out but do not tell which fault). The ball family is weighed
      against the race families by the same scores and margin: a ball call needs its lines to
      beat the ball-pass lines of both races, and a race call the ball's.

    Confidence is a product of logistic terms in log-ratio units (scale 0.3, i.e. a factor of
    1.35): how far the fundamental clears detection, how far the score margin clears ``log D``,
    and how far the confirming line clears ``R_c``. For ``none`` it is how far the best
    fundamental stays below detection.
    """
    tests = _Evidence(lines, config)
    scores = {f: tests.line_score(f) for f in FAULT_FUNDAMENTALS}
    own = {f: tests.fundamental(f) for f in FAULT_FUNDAMENTALS}
    margins = {f: -math.inf if ln is None else tests.margin[ln.name] for f, ln in own.items()}
    seen = [f for f, m in margins.items() if m >= 0]
    if not seen:
        top = max(margins.values())
        return FaultDecision("none", _logistic(-top / 0.3) if math.isfinite(top) else 1.0,
                             scores)
    best = max(seen, key=lambda f: scores[f])
    runner_up = max(s for f, s in scores.items() if f != best)
    margin = scores[best] - runner_up - math.log(config.dominance)
    confirm = tests.confirming_ratio(best)
    p_seen = _logistic(margins[best] / 0.3)
    p_margin = _logistic(margin / 0.3)
    p_confirm = _logistic((math.log(max(confirm, 1e-300)) - math.log(config.confirm_ratio)) / 0.3)
    if margin > 0 and confirm >= config.confirm_ratio:
        return FaultDecision(best, p_seen * p_margin * p_confirm, scores, best)
    return FaultDecision("unknown", p_seen * (1.0 - p_margin * p_confirm), scores, best)


# --- indicators ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Moments:
    """Count, mean, central sums M2..M4 and extremes of a block of samples.

    Blocks combine exactly (Pebay 2008, the pairwise update of central sums), which is how a
    stream keeps per-hop statistics and gets the window's without revisiting its samples.
    """

    n: int
    mean: float
    m2: float
    m3: float
    m4: float
    max: float
    min: float

    @classmethod
    def of(cls, x: np.ndarray) -> "Moments":
        mean = float(x.mean())
        d = x - mean
        d2 = d * d
        return cls(x.size, mean, float(d2.sum()), float((d2 * d).sum()), float((d2 * d2).sum()),
                   float(x.max()), float(x.min()))

    def __add__(self, other: "Moments") -> "Moments":
        na, nb = self.n, other.n
        n = na + nb
        delta = other.mean - self.mean
        m2 = self.m2 + other.m2 + delta ** 2 * na * nb / n
        m3 = (self.m3 + other.m3 + delta ** 3 * na * nb * (na - nb) / n ** 2
              + 3 * delta * (na * other.m2 - nb * self.m2) / n)
        m4 = (self.m4 + other.m4 + delta ** 4 * na * nb * (na * na - na * nb + nb * nb) / n ** 3
              + 6 * delta ** 2 * (na * na * other.m2 + nb * nb * self.m2) / n ** 2
              + 4 * delta * (na * other.m3 - nb * self.m3) / n)
        return Moments(n, self.mean + delta * nb / n, m2, m3, m4, max(self.max, other.max),
                       min(self.min, other.min))


def indicators(moments: Moments, spectrum: Spectrum,
               band_hz: tuple[float, float] | None = (0.0, 2000.0)) -> dict[str, float]:
    """The scalar indicators of a window.

    - ``rms``: root mean square about the mean, signal units.
    - ``kurtosis``: fourth standardised moment ``m4 / m2^2`` (Pearson; 3 for Gaussian noise).
    - ``peak``: largest deviation from the mean, signal units; ``crest_factor`` = peak / rms.
    - ``entropy``: normalised spectral Shannon entropy of the Welch power spectrum ``P_k`` over
      ``band_hz``: ``H = -sum p_k ln p_k / ln K``, ``p_k = P_k / sum P``, K bins; 0 for a single
      line, 1 for a flat spectrum. Dimensionless, independent of the signal's unit and scale.
    - ``centroid_hz``: spectral centroid, eq. (13), over ``band_hz`` (``None``: 0 .. fs/2) of the
      amplitude spectrum ``A_k``: ``sum f_k A_k / sum A_k``, Hz.

    A constant window gives zeros (no division by zero).
    """
    rms = math.sqrt(moments.m2 / moments.n)
    peak = max(moments.max - moments.mean, moments.mean - moments.min)
    f, a = spectrum.freqs_hz, spectrum.amplitude
    inside = np.ones(f.size, dtype=bool) if band_hz is None else \
        (f >= band_hz[0]) & (f <= band_hz[1])
    amp = a[inside]
    power = amp * amp
    total_a, total_p = float(amp.sum()), float(power.sum())
    if rms == 0.0 or total_a == 0.0 or amp.size < 2:
        return {"rms": rms, "kurtosis": 0.0, "crest_factor": 0.0, "peak": peak, "entropy": 0.0,
                "centroid_hz": 0.0}
    p = power[power > 0] / total_p
    return {
        "rms": rms,
        "kurtosis": moments.n * moments.m4 / moments.m2 ** 2,
        "crest_factor": peak / rms,
        "peak": peak,
        "entropy": float(-(p * np.log(p)).sum() / math.log(amp.size)),
        "centroid_hz": float((f[inside] * amp).sum() / total_a),
    }


# --- one window ---------------------------------------------------------------------------------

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
    (:class:`RollingAnalyzer`); they must be those of ``x``.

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


# --- a stream -----------------------------------------------------------------------------------

@dataclass
class _Block:
    """What one hop contributes: its moments and the Welch segments ending inside it."""

    moments: Moments
    inner_power: np.ndarray   # segments lying wholly inside the hop
    inner_count: int
    cross_power: np.ndarray   # segments that start in the previous hop
    cross_count: int


class RollingAnalyzer:
    """:func:`analyze` over a stream: a window of ``window_s`` every ``hop_s``.

    Samples arrive in chunks of any length (:meth:`push`). The moments and the Welch segments are
    computed once per hop, on that hop's samples, and combined over the window's hops, so their
    cost per update is proportional to the hop; the envelope, the kurtogram and the line search
    need the whole window. A window's result equals :func:`analyze` of the same samples.

    A gap (``first_sample`` other than the next expected index) or a new sample rate empties the
    window: the next result comes once a full window of contiguous samples has arrived. A window
    of constant samples gives no result (counted in :attr:`skipped`) rather than an error.
    """

    def __init__(self, fs_hz: float, bearing: Bearing, rpm: float, *, window_s: float = 1.0,
                 hop_s: float = 0.25, config: DiagnosticsConfig = DiagnosticsConfig()) -> None:
        self.bearing = bearing
        self.rpm = float(rpm)
        self._window_s, self._hop_s = float(window_s), float(hop_s)
        self._base_config = config
        self.gaps = 0
        """Resets caused by a gap in ``first_sample`` or a new sample rate."""
        self.skipped = 0
        """Windows that gave no analysis (constant samples, e.g. a dead sensor)."""
        fault_frequencies(bearing, rpm)  # validates the speed
        self._configure(fs_hz)

    def _configure(self, fs_hz: float) -> None:
        if not (math.isfinite(fs_hz) and fs_hz > 0):
            raise ValueError(f"sample rate must be a positive number of Hz, got {fs_hz!r}")
        hop = int(round(self._hop_s * fs_hz))
        window = int(round(self._window_s * fs_hz))
        if hop < 16 or window < hop:
            raise ValueError(f"need 16 <= hop <= window samples, got hop {hop}, window {window}")
        if window % hop:
            raise ValueError(f"window_s ({self._window_s}) must be a whole number of hops "
                             f"({self._hop_s} s)")
        # Welch half-segments must tile the hop so that segments align across hops.
        half_target = max(8, segment_length(fs_hz, self._base_config.segment_s, hop) // 2)
        parts = max(2, round(hop / half_target))
        while hop % parts:
            parts += 1
        self._half = hop // parts
        self.config = replace(self._base_config, segment_s=2 * self._half / fs_hz)
        nominal = fault_frequencies(self.bearing, self.rpm)
        if window / fs_hz < min_duration_s(nominal, self.config):
            raise ValueError(f"window {window / fs_hz:g} s is shorter than the "
                             f"{min_duration_s(nominal, self.config):.3g} s the analysis needs")
        self.fs_hz = float(fs_hz)
        self._hop, self._window = hop, window
        self._buffer = np.zeros(window)
        self._speed = np.full(window, np.nan)  # shaft speed of each sample, rev/s; NaN: unknown
        self.reset()

    @property
    def window_samples(self) -> int:
        return self._window

    @property
    def hop_samples(self) -> int:
        return self._hop

    def reset(self) -> None:
        """Forget the window (the next result needs a full window of new samples)."""
        self._blocks: deque[_Block] = deque(maxlen=self._window // self._hop)
        self._pending = np.zeros(0)  # samples of a hop not yet complete (fewer than a hop)
        self._pending_speed = np.zeros(0)  # and their shaft speeds
        self._filled = 0          # valid samples at the end of the buffer
        self._next_index: int | None = None  # stream index the next pushed sample must have
        self._position = 0        # stream index one past the newest sample in the buffer

    def set_speed(self, rpm: float) -> None:
        """A new nominal speed: the window restarts (lines of two speeds would smear)."""
        fault_frequencies(self.bearing, rpm)
        if rpm != self.rpm:
            self.rpm = float(rpm)
            self.reset()

    def push(self, samples: np.ndarray, *, first_sample: int | None = None,
             fs_hz: float | None = None, shaft_hz: np.ndarray | None = None) -> list[Analysis]:
        """Feed contiguous samples of one channel; return the analyses of every completed hop.

        Args:
            samples: 1-D, finite, units of the channel.
            first_sample: stream index of ``samples[0]``; a jump from the expected index resets.
            fs_hz: the stream's sample rate; a change resets (and re-plans the hop).
            shaft_hz: the shaft speed of every sample, rev/s (a speed channel), or None (not
                known). A window whose samples all have a positive speed is analysed with it
                (:func:`analyze`: in the order domain when it varies by more than the line
                search's tolerance); any other window at the nominal speed.

        Raises:
            ValueError: for samples that are not 1-D or not finite, or a speed channel of
                another length or not finite (nothing is changed then).
        """
        x = np.asarray(samples, dtype=float)
        if x.ndim != 1:
            raise ValueError(f"expected 1-D samples, got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("samples hold NaN or inf")
        if shaft_hz is None:
            speed = np.full(x.size, np.nan)
        else:
            speed = np.asarray(shaft_hz, dtype=float)
            if speed.shape != x.shape or not np.all(np.isfinite(speed)):
                raise ValueError(f"shaft_hz must hold one finite speed per sample ({x.size}), "
                                 f"got shape {speed.shape}")
        if fs_hz is not None and fs_hz != self.fs_hz:
            self._configure(float(fs_hz))
            self.gaps += 1
        if first_sample is not None:
            if self._next_index is not None and first_sample != self._next_index:
                self.reset()
                self.gaps += 1
            if self._next_index is None:
                self._position = int(first_sample) - self._pending.size
            self._next_index = int(first_sample) + x.size
        out = []
        start = 0
        if self._pending.size:  # complete the hop begun by earlier pushes
            start = min(x.size, self._hop - self._pending.size)
            self._pending = np.concatenate([self._pending, x[:start]])
            self._pending_speed = np.concatenate([self._pending_speed, speed[:start]])
            if self._pending.size < self._hop:
                return out
            self._collect(self._pending, self._pending_speed, out)
            self._pending = self._pending_speed = np.zeros(0)
        while x.size - start >= self._hop:  # whole hops straight from the chunk: linear cost
            self._collect(x[start:start + self._hop], speed[start:start + self._hop], out)
            start += self._hop
        if start < x.size:  # a copy: the tail must not keep a large chunk alive
            self._pending = x[start:].copy()
            self._pending_speed = speed[start:].copy()
        return out

    def _collect(self, hop: np.ndarray, speed: np.ndarray, out: list[Analysis]) -> None:
        result = self._add_hop(hop, speed)
        if result is not None:
            out.append(result)

    def _add_hop(self, hop: np.ndarray, speed: np.ndarray) -> Analysis | None:
        n, h, half = self._window, self._hop, self._half
        had_previous = self._filled >= h
        self._buffer[: n - h] = self._buffer[h:]
        self._buffer[n - h:] = hop
        self._speed[: n - h] = self._speed[h:]
        self._speed[n - h:] = speed
        self._filled = min(n, self._filled + h)
        self._position += h
        seg = 2 * half
        inner_power, inner_count = welch_power_sum(hop, seg)
        if had_previous:  # the one segment that starts in the previous hop, ends in this one
            cross_power, cross_count = welch_power_sum(self._buffer[n - h - half: n - h + half],
                                                       seg)
        else:
            cross_power, cross_count = np.zeros_like(inner_power), 0
        self._blocks.append(_Block(Moments.of(hop), inner_power, inner_count, cross_power,
                                   cross_count))
        if self._filled < n:
            return None
        blocks = list(self._blocks)
        moments = blocks[0].moments
        power = blocks[0].inner_power.copy()
        count = blocks[0].inner_count
        for b in blocks[1:]:
            moments = moments + b.moments
            power += b.inner_power + b.cross_power
            count += b.inner_count + b.cross_count
        spectrum = spectrum_from_power(power, count, seg, self.fs_hz)
        try:
            known = bool(np.all(self._speed > 0))  # (NaN compares False)
            result = analyze(self._buffer.copy(), self.fs_hz, self.bearing, self.rpm,
                             self.config, moments=moments, spectrum=spectrum,
                             shaft_hz=self._speed.copy() if known else None)
        except ValueError:  # a constant window (a dead sensor): nothing to analyse
            self.skipped += 1
            return None
        return replace(result, end_sample=self._position)

"""Spectra of a signal: the input check, the Welch amplitude spectrum and the envelope spectra.

Pure NumPy/SciPy. Every function works in the unit of the signal it is given (``u``: m/s^2 for
the simulator, g for the CWRU records): amplitude spectra in ``u``, the squared envelope and its
spectrum in ``u^2``, frequencies in Hz, durations in s.

- :func:`amplitude_spectrum`: Welch average of Hann-windowed segments (50 % overlap), scaled so
  that a sinusoid of amplitude ``a`` reads ``a``; :func:`welch_power_sum` and
  :func:`spectrum_from_power` are its two halves, so that a stream can add the segments of
  several hops (:mod:`~bearing_ros.analysis.rolling`).
- :func:`band_envelope`: band-pass (the band's FFT bins), analytic signal (one-sided spectrum),
  squared magnitude; :func:`squared_envelope_spectrum` is its amplitude spectrum,
  :func:`plain_envelope_spectrum` that of its square root, :func:`envelope_order_spectrum` that of
  the squared envelope resampled to shaft angle.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from ..defaults import SEGMENT_S
from . import order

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


def amplitude_spectrum(x: np.ndarray, fs_hz: float, segment_s: float = SEGMENT_S) -> Spectrum:
    """Welch-averaged amplitude spectrum, signal units (a sinusoid of amplitude a reads a)."""
    x = check_signal(x, fs_hz)
    nperseg = segment_length(fs_hz, segment_s, x.size)
    power, count = welch_power_sum(x, nperseg)
    return spectrum_from_power(power, count, nperseg, fs_hz)


# --- envelope -----------------------------------------------------------------------------------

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
    ``mean`` that mean. Its resolution is ``fs / len(x)``.

    A band of ``W`` rfft bins makes a squared envelope whose spectrum is exactly zero from bin
    ``W`` on (the autocorrelation of the band); the transform leaves rounding there, some 1e-17
    of the peak amplitude, whose pattern changes with the signal's unit. Those bins are set to
    zero, so that nothing downstream (a line's background, a normalised power) reads rounding as
    data."""
    env, fs_env = band_envelope(x, fs_hz, band_hz, x_fft)
    ses = _line_spectrum(env, fs_env)
    lo, hi = _band_bins(x.size, fs_hz, band_hz)
    ses.amplitude[hi - lo:] = 0.0
    return ses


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

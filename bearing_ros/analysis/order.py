"""Order tracking: the shaft angle of every sample, and signals resampled to uniform shaft angle.

Pure NumPy/SciPy, no ROS; it imports nothing else of the package, so
:mod:`~bearing_ros.analysis.spectra` can build the envelope order spectrum on it.

At varying speed a bearing's fault lines smear in a spectrum over time, but they stay put over
shaft angle: BPFO / f_r, BPFI / f_r, BSF / f_r and FTF / f_r are constants of the geometry
(*orders*, events per shaft revolution). Resampling to uniform shaft angle turns the fault lines
back into lines (:func:`resample_to_angle`). The angle comes from one of:

- **a speed channel** (:func:`angle_from_speed`): the shaft speed of every sample, in rev/s
  (Hz, the unit used throughout: ``shaft_hz``; files and topics carrying rpm are converted where
  they are read). The angle is its running trapezoidal integral.
- **a tacho pulse train** (:func:`tacho_pulse_times`, :func:`angle_from_tacho`): the times of
  ``pulses_per_rev`` pulses per revolution; the angle is a monotone cubic (PCHIP) through them.
- **no tacho** (:func:`track_speed`): a line of known order (the shaft line 1x, or a fault line)
  followed across short-time spectra, its frequency over its order giving the speed.

Angles are in revolutions (1 = one shaft turn), times in s, speeds in rev/s.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import interpolate


def check_speed(shaft_hz: np.ndarray, n: int) -> np.ndarray:
    """``shaft_hz`` as a float array of ``n`` finite positive speeds, rev/s, or a one-line
    :class:`ValueError`."""
    speed = np.asarray(shaft_hz, dtype=float)
    if speed.shape != (n,):
        raise ValueError(f"speed channel has shape {speed.shape}, expected one value per sample "
                         f"({n},)")
    if not np.all(np.isfinite(speed)):
        raise ValueError("speed channel holds NaN or inf")
    if speed.min() <= 0:
        raise ValueError(f"speed channel must be positive (rev/s) at every sample for order "
                         f"tracking; got {speed.min():g} .. {speed.max():g}")
    return speed


def speed_variation(shaft_hz: np.ndarray) -> float:
    """Relative spread of a speed channel: ``max / min - 1`` (0 at constant speed)."""
    speed = np.asarray(shaft_hz, dtype=float)
    return float(speed.max() / speed.min() - 1.0)


def angle_from_speed(shaft_hz: np.ndarray, fs_hz: float) -> np.ndarray:
    """Shaft angle of every sample, revolutions from the first: trapezoidal integral of the speed
    (exact for a speed linear between samples)."""
    speed = np.asarray(shaft_hz, dtype=float)
    angle = np.empty(speed.size)
    angle[0] = 0.0
    np.cumsum(0.5 * (speed[1:] + speed[:-1]) / fs_hz, out=angle[1:])
    return angle


def tacho_pulse_times(tacho: np.ndarray, fs_hz: float, level: float | None = None) -> np.ndarray:
    """Times of the rising crossings of ``level`` (default: midway between the signal's 5 and 95
    % quantiles) in a sampled tacho signal, s, each interpolated linearly between its two
    samples."""
    y = np.asarray(tacho, dtype=float)
    if level is None:
        low, high = np.quantile(y, [0.05, 0.95])
        level = 0.5 * (low + high)
    below = y[:-1] < level
    k = np.flatnonzero(below & (y[1:] >= level))
    frac = (level - y[k]) / (y[k + 1] - y[k])
    return (k + frac) / fs_hz


def angle_from_tacho(pulse_times_s: np.ndarray, t_s: np.ndarray,
                     pulses_per_rev: int = 1) -> np.ndarray:
    """Shaft angle at times ``t_s``, revolutions from the first pulse, from the times of a tacho's
    pulses (``pulses_per_rev`` per revolution): a monotone cubic through (pulse time, k /
    pulses_per_rev), extrapolated linearly at the last pulse speed outside the pulses.

    Raises:
        ValueError: for fewer than 3 pulses or pulse times that do not increase.
    """
    p = np.asarray(pulse_times_s, dtype=float)
    if p.size < 3 or not np.all(np.diff(p) > 0):
        raise ValueError(f"need at least 3 increasing tacho pulse times, got {p.size}")
    revs = np.arange(p.size) / pulses_per_rev
    spline = interpolate.PchipInterpolator(p, revs, extrapolate=False)
    t = np.asarray(t_s, dtype=float)
    angle = spline(t)
    first = (revs[1] - revs[0]) / (p[1] - p[0])
    last = (revs[-1] - revs[-2]) / (p[-1] - p[-2])
    angle = np.where(t < p[0], revs[0] + (t - p[0]) * first, angle)
    return np.where(t > p[-1], revs[-1] + (t - p[-1]) * last, angle)


def track_speed(x: np.ndarray, fs_hz: float, order: float, band_hz: tuple[float, float], *,
                frame_s: float = 0.25, max_step: float = 0.05) -> np.ndarray:
    """Tacholess: the shaft speed of every sample, rev/s, from a line of known ``order``.

    Short-time spectra (Hann frames of ``frame_s``, 75 % overlap, zero-padded 4x) are searched
    for the line inside ``band_hz`` (Hz; the line's range over the run): the strongest frame's
    peak first, then frame by frame forward and backward within ``max_step`` (relative) of the
    previous frame's frequency (a ridge: the line cannot jump). Each peak is refined by a parabola
    through its log magnitudes; frequency over ``order`` at the frame centres, interpolated
    linearly to every sample (held at the ends), is the speed.

    Raises:
        ValueError: for a record shorter than two frames or a band the frames cannot resolve.
    """
    x = np.asarray(x, dtype=float)
    frame = int(round(frame_s * fs_hz))
    hop = max(1, frame // 4)
    if x.size < 2 * frame or frame < 16:
        raise ValueError(f"tacholess tracking needs at least two {frame_s:g} s frames, got "
                         f"{x.size / fs_hz:.3g} s")
    nfft = 4 * frame
    starts = np.arange(0, x.size - frame + 1, hop)
    frames = x[starts[:, None] + np.arange(frame)[None, :]]
    frames = (frames - frames.mean(axis=1, keepdims=True)) * np.hanning(frame)
    mag = np.abs(np.fft.rfft(frames, n=nfft, axis=1))
    df = fs_hz / nfft
    lo, hi = int(math.ceil(band_hz[0] / df)), int(math.floor(band_hz[1] / df))
    if hi - lo < 2:
        raise ValueError(f"band {band_hz[0]:g}-{band_hz[1]:g} Hz holds fewer than 3 bins of "
                         f"the {frame_s:g} s frames")
    log = np.log(mag + 1e-300)
    peaks = np.empty(starts.size)

    def peak(i: int, centre: float | None) -> float:
        a, b = lo, hi
        if centre is not None:
            a = max(lo, int(math.floor(centre * (1 - max_step) / df)))
            b = min(hi, int(math.ceil(centre * (1 + max_step) / df)))
        k = a + int(np.argmax(mag[i, a:b + 1]))
        if 0 < k < nfft // 2:
            y0, y1, y2 = log[i, k - 1], log[i, k], log[i, k + 1]
            den = y0 - 2 * y1 + y2
            shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
            return (k + max(-0.5, min(0.5, shift))) * df
        return k * df

    first = int(np.argmax(mag[:, lo:hi + 1].max(axis=1)))
    peaks[first] = peak(first, None)
    for i in range(first + 1, starts.size):
        peaks[i] = peak(i, peaks[i - 1])
    for i in range(first - 1, -1, -1):
        peaks[i] = peak(i, peaks[i + 1])
    centres = (starts + frame / 2) / fs_hz
    return np.interp(np.arange(x.size) / fs_hz, centres, peaks / order)


def resample_to_angle(y: np.ndarray, angle_rev: np.ndarray,
                      samples_per_rev: float) -> tuple[np.ndarray, float]:
    """``y`` (sampled at the angles ``angle_rev``, increasing) at uniform angle steps of
    ``1 / samples_per_rev`` revolutions from its first angle, by linear interpolation; returns the
    resampled signal and the number of whole steps' worth of revolutions it spans."""
    angle = np.asarray(angle_rev, dtype=float)
    if not np.all(np.diff(angle) > 0):
        raise ValueError("the shaft angle must increase (the speed must stay positive)")
    steps = int(math.floor((angle[-1] - angle[0]) * samples_per_rev)) + 1
    grid = angle[0] + np.arange(steps) / samples_per_rev
    return np.interp(grid, angle, y), (steps - 1) / samples_per_rev

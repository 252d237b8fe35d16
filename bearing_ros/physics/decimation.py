"""The decimation of the integrator's fine grid to the output rate: a linear-phase Kaiser FIR.

The integrator (:mod:`bearing_ros.physics.integrator`) steps on a fine grid of ``M`` samples per
output sample (:func:`oversample_for`); its sensor acceleration is filtered by
:func:`decimation_filter` (pass band to 0.4 fs, stop band from 0.5 fs, 80 dB; 153 taps at M = 3)
centred on each output time, so output sample k is the filtered acceleration at exactly
``t_k = k / fs``. :func:`decimate_from_start` applies the same filter, alignment and start-up to
a whole signal (the reference solution, before comparing). The rig's DAQ filter
(:mod:`~bearing_ros.physics.chain`) is the same design at the output rate (:func:`lowpass_taps`
with ``oversample`` 1).
"""

from __future__ import annotations

import functools
import math

import numba as nb
import numpy as np

OVERSAMPLE = 3
"""Fine-grid steps per output sample at the default rate (integration step 1 / (OVERSAMPLE fs))."""
MIN_FINE_RATE_HZ = 76800.0
"""Slowest fine grid (integration rate), Hz: lower output rates get a larger oversampling factor
(:func:`oversample_for`), so the step never grows past the one the accuracy was measured at."""
FIR_ATTENUATION_DB = 80.0
"""Stop-band attenuation of the decimation filter, dB."""
FIR_PASS_FRACTION = 0.4
"""Pass-band edge of the decimation filter as a fraction of the output rate fs."""

def oversample_for(fs_hz: float) -> int:
    """Fine-grid steps per output sample at output rate fs_hz: at least ``OVERSAMPLE`` and enough
    for a fine rate of ``MIN_FINE_RATE_HZ``."""
    return max(OVERSAMPLE, math.ceil(MIN_FINE_RATE_HZ / fs_hz - 1e-9))


def decimation_filter(oversample: int = OVERSAMPLE) -> np.ndarray:
    """Taps of the linear-phase anti-aliasing FIR used to decimate the fine grid by ``oversample``.

    Kaiser-window design (the formulas of ``scipy.signal.kaiserord`` and ``firwin``, in NumPy so
    that a process does not pay for importing scipy.signal at start-up): pass band to
    ``FIR_PASS_FRACTION * fs``, stop band from ``fs / 2`` with ``FIR_ATTENUATION_DB``, unit DC
    gain; an odd length, so the group delay is a whole number ``(len - 1) / 2`` of fine samples.
    """
    if not isinstance(oversample, (int, np.integer)) or oversample < 2:
        raise ValueError(f"oversample must be an integer >= 2, got {oversample!r}")
    return lowpass_taps(oversample)


@functools.lru_cache(maxsize=8)
def lowpass_taps(oversample: int) -> np.ndarray:
    """The design of :func:`decimation_filter` at ``oversample`` times the output rate: pass
    band to ``FIR_PASS_FRACTION * fs``, stop band from ``fs / 2`` (``oversample`` 1: the same
    specification at the output rate, the rig's DAQ filter, :mod:`~bearing_ros.physics.chain`).
    """
    a = FIR_ATTENUATION_DB
    width = (0.5 - FIR_PASS_FRACTION) * 2 / oversample  # transition, as a fraction of Nyquist
    numtaps = int(math.ceil((a - 7.95) / (2.285 * math.pi * width) + 1)) | 1
    beta = 0.1102 * (a - 8.7) if a > 50 else 0.5842 * (a - 21) ** 0.4 + 0.07886 * (a - 21)
    cutoff = (0.5 + FIR_PASS_FRACTION) / oversample  # mid-transition, fraction of Nyquist
    m = np.arange(numtaps) - (numtaps - 1) / 2
    taps = cutoff * np.sinc(cutoff * m) * np.kaiser(numtaps, beta)
    taps /= taps.sum()
    taps.setflags(write=False)
    return taps


def decimate(fine: np.ndarray, taps: np.ndarray, oversample: int, n: int) -> np.ndarray:
    """Polyphase FIR decimation: ``out[..., k] = sum_j taps[j] fine[..., k*oversample + L-1 - j]``.

    ``fine`` (..., m) must hold at least ``(n - 1) * oversample + len(taps)`` samples; the output
    sample k is centred on fine sample ``k * oversample + (L - 1) / 2``. Only the n needed
    windows are computed (compiled loop).
    """
    if fine.shape[-1] < (n - 1) * oversample + taps.size:
        raise ValueError(f"decimate: {fine.shape[-1]} fine samples cannot give {n} outputs")
    rows = np.ascontiguousarray(fine.reshape(-1, fine.shape[-1]))
    out = np.empty((rows.shape[0], n))
    _fir_decimate(rows, np.ascontiguousarray(taps[::-1]), oversample, out)
    return out.reshape(fine.shape[:-1] + (n,))


@nb.njit(cache=True, fastmath=True, nogil=True)
def _fir_decimate(rows: np.ndarray, reversed_taps: np.ndarray, oversample: int,
                  out: np.ndarray) -> None:
    """Polyphase form: each of the ``oversample`` phases of a row, copied contiguous, is filtered
    by its sub-filter with the output index innermost (unit stride, vectorised, no reductions);
    the sum order of every output is fixed by its window alone, so chunking does not change it."""
    length = reversed_taps.size
    n = out.shape[1]
    acc = np.empty(n)
    for r in range(rows.shape[0]):
        acc[:] = 0.0
        for phase in range(oversample):
            m = (rows.shape[1] - phase + oversample - 1) // oversample
            stream = np.empty(m)
            for q in range(m):
                stream[q] = rows[r, phase + oversample * q]
            for i in range((length - phase + oversample - 1) // oversample):
                c = reversed_taps[phase + oversample * i]
                for k in range(n):
                    acc[k] += c * stream[i + k]
        for k in range(n):
            out[r, k] = acc[k]


def decimate_from_start(fine: np.ndarray, oversample: int = OVERSAMPLE) -> np.ndarray:
    """Output samples of a fine-grid signal that starts at t = 0, as the simulator filters it.

    ``fine[..., i]`` is the signal at ``i / (oversample fs)``; before t = 0 it is held at its first
    value. Returns every output sample whose filter window the signal covers: the same filter,
    alignment and start-up as :class:`StreamingSimulator` (used to filter the reference solution
    identically before comparing).
    """
    taps = decimation_filter(oversample)
    delay = (taps.size - 1) // 2
    n = (fine.shape[-1] - 1 - delay) // oversample + 1
    if n <= 0:
        return np.zeros(fine.shape[:-1] + (0,))
    pad = np.repeat(fine[..., :1], delay, axis=-1)
    return decimate(np.concatenate([pad, fine], axis=-1), taps, oversample, n)

"""The one-window analysis over a stream: :class:`RollingAnalyzer`, a window of ``window_s``
every ``hop_s``.

Pure NumPy, no ROS. Samples in the unit of the channel, times in s, rates in Hz, positions in
samples of the stream. The moments and the Welch segments are kept per hop, so that part of the
work per update is proportional to the hop, and a gap or a change of sample rate restarts the
window; each window's result is :func:`~bearing_ros.analysis.diagnostics.analyze` of its samples.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from ..defaults import HOP_S, WINDOW_S
from ..physics.bearing import Bearing, fault_frequencies
from .diagnostics import Analysis, analyze, min_duration_s
from .diagnostics_config import DiagnosticsConfig
from .indicators import Moments
from .spectra import segment_length, spectrum_from_power, welch_power_sum
from .speed import Shaft

WIDE_REUSE_S = 10.0
"""How long a window's wide shaft search (the input check's, over 0.25-4x the stated speed) is
reused by the windows after it, s of stream: it checks the stream's facts, not the bearing, and
costs as much as the rest of the analysis. A reset (gap, new rate or speed) searches afresh."""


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
    need the whole window. A window's result equals :func:`analyze` of the same samples, but for
    the input check's wide shaft search, which a window takes from one at most
    :data:`WIDE_REUSE_S` before it (``analyze(..., wide=)``).

    A gap (``first_sample`` other than the next expected index) or a new sample rate empties the
    window: the next result comes once a full window of contiguous samples has arrived. A window
    of constant samples gives no result (counted in :attr:`skipped`) rather than an error.
    """

    def __init__(self, fs_hz: float, bearing: Bearing, rpm: float, *, window_s: float = WINDOW_S,
                 hop_s: float = HOP_S, config: DiagnosticsConfig = DiagnosticsConfig()) -> None:
        self.bearing = bearing
        self.rpm = float(rpm)
        self._window_s, self._hop_s = float(window_s), float(hop_s)
        self._base_config = config
        self.gaps = 0
        """Resets caused by a gap in ``first_sample`` or a new sample rate."""
        self.keep_windows = False
        """Keep each analysed window's samples in :attr:`windows` (in the order of the
        analyses returned), for a caller that needs them (a clearance at another rate)."""
        self.windows: list[np.ndarray] = []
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
        self._wide: tuple[Shaft, int] | None = None  # the last wide search and its end sample

    @property
    def position(self) -> int:
        """Stream index one past the newest sample taken in (the pending part of a hop
        included)."""
        return self._position + self._pending.size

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
                (:func:`analyze`: in the order domain when it varies by more than
                ``family_slip``); any other window at the nominal speed.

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
        window = self._buffer.copy()
        try:
            known = bool(np.all(self._speed > 0))  # (NaN compares False)
            wide = self._wide
            if wide is not None and self._position - wide[1] >= WIDE_REUSE_S * self.fs_hz:
                wide = None
            result = analyze(window, self.fs_hz, self.bearing, self.rpm,
                             self.config, moments=moments, spectrum=spectrum,
                             shaft_hz=self._speed.copy() if known else None,
                             wide=None if wide is None else wide[0])
        except ValueError:  # a constant window (a dead sensor): nothing to analyse
            self.skipped += 1
            return None
        if wide is None and not known and not result.shaft.found:  # it searched: keep it
            self._wide = (result.shaft, self._position)
        if self.keep_windows:
            self.windows.append(window)
        return replace(result, end_sample=self._position)
